"""The course book (``make book``, ``book/``): built once at smoke, then read the way a visitor would.

The build (``book/navlab_book.py``: the student copies of the session's student release, then Sphinx + MyST-NB
executing the six chapters, strict) runs once per test session, whatever the number of pytest workers: the
first worker to need it builds under a file lock and the others reuse its result (tests/session_once.py),
because every build writes the same ``book/_build/``. The checks on it:

* every chapter page (notebooks 01-06) exists and carries figures (``<img>`` of executed outputs), and so
  does every chapter's notes page;
* no page shows a traceback or an error output;
* every relative ``<a href>`` and ``<img src>`` resolves to a file of the built book (and its ``#anchor`` to an
  id there);
* the course pages are the syllabus and the assignments' student copies, and nothing of the instructors';
* a screenshot of chapter 04 in Debian's chromium goes to ``results/screenshots/book_ch04.png``.

The checks are shown rejecting wrong answers on small inputs: the link check on a tiny HTML tree with a
broken link, the error check on a page with a traceback, and book/conf.py itself on a tiny project with a
broken link and a failing cell (the build must fail and name both, and pass once both are fixed).

Without the book's tools (``make setup-test`` installs the extras ``book`` and ``course``) or chromium the
slow tests are skipped with the install line; under ``CI=true`` that is a failure instead.
"""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "browser"))  # the project's chromium helper (as tests/deploy/ uses it)
from navlab_lab_driver import browser_missing_reason, in_ci  # noqa: E402

SCREENSHOT = REPO / "results" / "screenshots" / "book_ch04.png"
#: one build of the book at smoke on the 2-core machine takes minutes (release ~1-2 min, six notebooks, Sphinx);
#: far more than make test's per-test --timeout, which would otherwise count the fixture's build against the
#: first test that needs it
BUILD_TIMEOUT_S = 2400
INSTALL_HINT = "`make setup-test` installs them (the extras book and course: `.venv/bin/pip install -c constraints.txt -e '.[book,course]'`)"


def _load_book_module():
    """book/navlab_book.py, the module conf.py and `make book` use (it is not part of the navlab package)."""
    spec = importlib.util.spec_from_file_location("navlab_book", REPO / "book" / "navlab_book.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclass looks its own module up while it is defined
    spec.loader.exec_module(module)
    return module


book = _load_book_module()


def _installed(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except ModuleNotFoundError:  # the parent of a dotted name (sphinxcontrib) is missing
        return False


def _book_missing_reason() -> str | None:
    """Why the book cannot be built here (its extra `book`, and otter-grader for the student release), or None."""
    missing = [m for m in ("sphinx", "myst_nb", "sphinx_book_theme", "sphinxcontrib.bibtex", "otter") if not _installed(m)]
    return f"the book's tools are not installed ({', '.join(missing)}); {INSTALL_HINT}" if missing else None


def _require(reason: str | None, what: str) -> None:
    if reason:
        if in_ci():
            pytest.fail(f"CI=true and {what} cannot run: {reason}", pytrace=False)
        pytest.skip(f"{what} skipped: {reason}")


@pytest.fixture(scope="module")
def built_book(tmp_path_factory, course_release) -> Path:
    """The book built at smoke into book/_build/html, once per session (tests/session_once.py: a file lock across
    xdist workers), from the session's student release (tests/conftest.py's course_release, which the release
    tests read too) instead of a release of its own."""
    _require(_book_missing_reason(), "the book build")
    from session_once import once

    def build(folder):
        # like every test, the build's notebooks see an empty user-agent folder (tests/conftest.py)
        env = dict(os.environ, NAVLAB_USER_PRETRAINED=str(folder / "user_pretrained"))
        try:
            report = book.build("smoke", base_env=env, release=course_release)
        except subprocess.CalledProcessError as err:
            log = book.BUILD / "warnings.log"
            tail = "\n".join(log.read_text(errors="replace").splitlines()[-40:]) if log.is_file() else "(no warnings.log)"
            raise RuntimeError(f"{err}\nSphinx's warnings (book/_build/warnings.log):\n{tail}") from None
        return {"html": str(report.html), "release_s": report.release_s, "sphinx_s": report.sphinx_s}

    result = once(tmp_path_factory, "navlab_book_build", build)
    if not result["ok"]:
        pytest.fail(f"the book did not build at smoke: {result['error']}", pytrace=False)
    print(f"[book] built in {result['seconds']:.0f} s (student copies {result['release_s']:.0f} s, "
          f"sphinx {result['sphinx_s']:.0f} s)")
    return Path(result["html"])


def _chapters() -> list[str]:
    return sorted(p.stem for p in (REPO / "notebooks").glob("0[1-6]_*.ipynb"))


def _images(page: Path) -> list[str]:
    return [value for attr, value in book._parse(page).refs if attr == "src"]


# ----------------------------------------------------------------------------- the checks, shown failing
def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_link_check_rejects_broken_links_and_accepts_good_ones(tmp_path):
    _write(tmp_path / "_images" / "fig.png", "png")
    _write(tmp_path / "docs" / "ch01.html", '<h1 id="top">ch01</h1><img src="../_images/fig.png">'
                                            '<a href="../index.html#intro">back</a><a href="#top">top</a>')
    good = ('<p id="intro"></p><a href="docs/ch01.html">ch01</a><a href="docs/ch01.html#top">ch01 top</a>'
            '<a href="https://example.org/missing.html">external</a><a href="mailto:x@y">mail</a>'
            '<img src="data:image/png;base64,AAAA"><img src="_images/fig.png"><a href="#">nothing</a>')
    _write(tmp_path / "index.html", good)
    assert book.internal_link_problems(tmp_path) == []

    broken = {  # each alone must be rejected
        '<a href="docs/ch02.html">a missing page</a>': "no file",
        '<img src="_images/missing.png">': "no file",
        '<a href="docs/ch01.html#nowhere">a missing anchor</a>': "no id 'nowhere'",
        '<a href="docs/">a folder without index.html</a>': "without index.html",
        '<a href="#absent">a missing anchor on the same page</a>': "no id 'absent'",
    }
    for snippet, why in broken.items():
        _write(tmp_path / "index.html", good + snippet)
        problems = book.internal_link_problems(tmp_path)
        assert len(problems) == 1 and why in problems[0] and problems[0].startswith("index.html: "), (snippet, problems)


def test_error_check_rejects_a_page_with_a_traceback(tmp_path):
    _write(tmp_path / "ok.html", '<div class="cell_output docutils container"><img src="x.png"></div>')
    assert book.error_output_problems(tmp_path) == []
    # what MyST-NB writes for an error output (navlab's notebooks have none: the build stops on a cell error)
    _write(tmp_path / "bad.html", '<div class="output traceback highlight-ipythontb notranslate"><pre>'
                                  'ZeroDivisionError    Traceback (most recent call last)</pre></div>')
    problems = book.error_output_problems(tmp_path)
    assert problems and all(p.startswith("bad.html: ") for p in problems)


def test_report_page_uses_the_committed_report_once_it_exists(tmp_path):
    placeholder = "# Reproduction report\n\nnot built yet: make report\n"
    assert book.report_source(tmp_path) is None
    assert book.report_page_source(placeholder, tmp_path) == placeholder
    _write(tmp_path / "docs" / "report" / "report.md", "# Report\n")
    assert book.report_source(tmp_path) == tmp_path / "docs" / "report" / "report.md"
    assert "{include} ../docs/report/report.md" in book.report_page_source(placeholder, tmp_path)
    _write(tmp_path / "docs" / "report" / "index.md", "# Report\n")  # index.md wins over report.md
    assert "{include} ../docs/report/index.md" in book.report_page_source(placeholder, tmp_path)


def test_instructor_only_links_are_the_release_s_instructor_only_paths():
    assert book.instructor_only_target("course/INSTRUCTORS")
    assert book.instructor_only_target("course/solutions/01_q_learning_vs_sarsa")
    assert not book.instructor_only_target("course/README")
    assert not book.instructor_only_target("docs/notation")


def test_bibliography_has_every_study_and_only_what_it_knows():
    from navlab.papers import citation, studies

    bib = book.bibtex_entries({s: citation(s) for s in studies()})
    for study in studies():
        assert f"@misc{{{study}," in bib
    entry = book.bibtex_entries({"x": {"title": "T", "authors": [], "venue": "v", "year": None, "doi": None, "note": "n"}})
    assert "author" not in entry and "year" not in entry and "title = {{T}}" in entry


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_the_book_s_configuration_fails_on_a_broken_link_and_on_a_cell_error(tmp_path):
    """book/conf.py with the book's sphinx-build flags, on a three-page project: fixed, it builds; with a broken
    link and a failing cell, the build fails and its warnings name both. (One broken build shows both: with
    ``--keep-going`` every warning is reported, and ``-W`` makes any one of them fail the build; the fixed build
    shows that nothing else does. Two Sphinx runs instead of three: each starts Sphinx and a kernel.)"""
    _require(_book_missing_reason(), "the book's strictness check")
    import nbformat

    def project(name: str, link: str, cell: str) -> Path:
        src = tmp_path / name / "src"
        _write(src / "index.md", "# Tiny\n\n```{toctree}\npage\nnb\n```\n")
        _write(src / "page.md", f"# Page\n\nSee [the notebook]({link}).\n")
        nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_markdown_cell("# Notebook"), nbformat.v4.new_code_cell(cell)])
        nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
        nbformat.write(nb, src / "nb.ipynb")
        return src

    def sphinx(src: Path) -> subprocess.CompletedProcess:
        out = src.parent
        cmd = book.sphinx_command(out / "html", out / "doctrees", out / "warnings.log", 60, srcdir=src,
                                  overrides={"root_doc": "index", "include_patterns": "index.md,page.md,nb.ipynb"})
        return subprocess.run(cmd, cwd=src, env=book.build_env("smoke"), capture_output=True, text=True, timeout=300)

    ok = sphinx(project("ok", "nb.ipynb", "print(6 * 7)"))
    assert ok.returncode == 0, ok.stdout[-3000:] + ok.stderr[-3000:]
    assert (tmp_path / "ok" / "warnings.log").read_text().strip() == ""
    bad = sphinx(project("bad", "missing.md", "1 / 0"))
    warnings = (tmp_path / "bad" / "warnings.log").read_text()
    assert bad.returncode != 0, bad.stdout[-3000:]
    assert "missing" in warnings and "page" in warnings, warnings  # the broken link, named with its page
    assert "ZeroDivisionError" in warnings and "nb" in warnings, warnings  # the failing cell, with its notebook


# ------------------------------------------------------------------------------------------- the book
@pytest.mark.slow
@pytest.mark.timeout(BUILD_TIMEOUT_S)
def test_every_chapter_page_exists_and_carries_its_figures(built_book):
    chapters = _chapters()
    assert [c[:2] for c in chapters] == ["01", "02", "03", "04", "05", "06"]
    for chapter in chapters:
        page = built_book / "notebooks" / f"{chapter}.html"
        assert page.is_file(), f"no page for notebook {chapter}"
        figures = [src for src in _images(page) if "_images/" in src]
        assert figures, f"{chapter}: the executed notebook's page shows no figure"
        assert all((page.parent / src).is_file() for src in figures), chapter
    for n in range(1, 7):
        assert (built_book / "docs" / f"ch0{n}.html").is_file(), f"no page for docs/ch0{n}.md"


@pytest.mark.slow
@pytest.mark.timeout(BUILD_TIMEOUT_S)
def test_no_page_shows_a_traceback(built_book):
    assert book.error_output_problems(built_book) == []


@pytest.mark.slow
@pytest.mark.timeout(BUILD_TIMEOUT_S)
def test_every_internal_link_resolves(built_book):
    assert book.internal_link_problems(built_book) == []
    # and the check had links to check: the landing page reaches every chapter and the course
    landing = {value for _, value in book._parse(built_book / "book" / "index.html").refs}
    for chapter in _chapters():
        assert f"../notebooks/{chapter}.html" in landing, chapter
    assert "../course/README.html" in landing


@pytest.mark.slow
@pytest.mark.timeout(BUILD_TIMEOUT_S)
def test_the_book_holds_the_course_pages_and_nothing_of_the_instructors(built_book):
    assert (built_book / "course" / "README.html").is_file()
    from navlab.course.otter_tools import list_assignments

    student = built_book / "book" / "_build" / "student" / "course" / "assignments"
    for name in list_assignments():
        assert (student / name / f"{name}.html").is_file(), f"no student copy of {name} in the book"
    # the masters (course/assignments/), the worked solutions and the instructors' guide are never pages
    leaked = [p.relative_to(built_book).as_posix() for p in built_book.rglob("*")
              if p.relative_to(built_book).as_posix().startswith(("course/assignments", "course/solutions", "course/INSTRUCTORS"))]
    assert leaked == []
    for page in ("notation", "ch01", "ch06"):
        assert (built_book / "docs" / f"{page}.html").is_file()
    report = (built_book / "book" / "report.html").read_text()
    if book.report_source() is None:
        text = re.sub(r"<[^>]+>", "", report)  # the command is in a highlighted code block: one span per word
        assert "not built yet" in text and "make report" in text
    from navlab.papers import citation, studies

    references = (built_book / "book" / "references.html").read_text()
    for study in studies():  # the bibliography, from data/paper_tables/<study>/citation.json
        assert citation(study)["title"] in references, study


@pytest.mark.slow
@pytest.mark.timeout(BUILD_TIMEOUT_S)
def test_screenshot_of_chapter_04(built_book):
    _require(browser_missing_reason(), "the book's screenshot")
    from navlab_lab_driver import launch_chromium, new_page

    [chapter] = [c for c in _chapters() if c.startswith("04_")]
    url = (built_book / "notebooks" / f"{chapter}.html").as_uri()
    SCREENSHOT.parent.mkdir(parents=True, exist_ok=True)
    with launch_chromium() as browser:
        page = new_page(browser, viewport=(1400, 1000))
        try:
            page.goto(url, wait_until="load", timeout=120_000)  # CDN scripts (MathJax) fail fast offline
            figure = page.locator("div.cell_output img").first
            figure.scroll_into_view_if_needed()
            page.wait_for_function("img => img.complete && img.naturalWidth > 0", arg=figure.element_handle())
            assert page.locator("nav.bd-links a", has_text="PPO").count() >= 1  # the book's sidebar is there
            page.screenshot(path=str(SCREENSHOT))
        finally:
            page.context.close()
    assert SCREENSHOT.stat().st_size > 10_000
