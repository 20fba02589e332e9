"""The course book: which files it reads, how it is built, and the checks on the built HTML.

One module, used three ways:

* ``book/conf.py`` (the Sphinx configuration) takes the page list, the report wiring and the bibliography
  from here;
* ``make book`` runs ``python book/navlab_book.py --budget smoke|quick|full`` (:func:`build`);
* ``tests/test_book.py`` runs :func:`build` once and applies :func:`internal_link_problems` and
  :func:`error_output_problems` to the result.

The book is Sphinx + MyST-NB + sphinx-book-theme (what Jupyter Book 1 wraps; ``book/README.md`` says why
not Jupyter Book 2). Sphinx's source folder is the **repository root**, so the book reads ``README.md``,
``notebooks/``, ``docs/`` and ``course/README.md`` where they are (nothing is copied, and the relative links
between them, such as ``course/README.md`` -> ``../docs/notation.md``, are the links the book resolves);
``include_patterns`` (:func:`source_patterns`) limits it to the pages listed there. The one exception is the
assignments: the book shows their *student copies*, which only exist once ``navlab course release`` has
written them (into ``book/_build/student/``); the masters in ``course/assignments/`` and the worked solutions
in ``course/solutions/`` are never sources.
"""

from __future__ import annotations

import argparse
import os
import posixpath
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

REPO = Path(__file__).resolve().parents[1]
BOOK = REPO / "book"
#: everything a build writes (git-ignored): html/, doctrees/, jupyter_execute/, student/, navlab.bib, warnings.log
BUILD = BOOK / "_build"
#: where ``navlab course release`` writes the student copies the book shows (inside the source folder,
#: because Sphinx reads only files under it)
STUDENT_DIR = "book/_build/student"
#: the student copy of each assignment, as ``navlab course release`` lays it out
STUDENT_ASSIGNMENTS = f"{STUDENT_DIR}/course/assignments/*/*.ipynb"
#: the committed paper-scale report (``make report``), first match wins
REPORT_CANDIDATES = ("docs/report/index.md", "docs/report/report.md")
#: the book's own page that shows the report, or says how to build it while there is none
REPORT_PAGE = "book/report"
#: per-cell timeout (seconds) while the build executes the chapters; the Makefile's CELL_TIMEOUT
DEFAULT_CELL_TIMEOUT = 300

#: Folders Sphinx must not even walk (``include_patterns`` alone filters files, but Sphinx would still list
#: every file of .venv/, results/ and data/ before filtering them).
EXCLUDED = (
    ".venv", ".git", ".ci", "results", "data", "src", "tests", "benchmarks", "binder", "deploy",
    "jupyter-config", "course/_build", "course/assignments", "course/solutions", "book/_build/html",
    "book/_build/doctrees", "book/_build/jupyter_execute", "**/.ipynb_checkpoints", "**/__pycache__",
)


def source_patterns() -> list[str]:
    """Every file the book reads, as Sphinx ``include_patterns`` (relative to the repository root)."""
    return [
        "book/index.md", "book/setup.md", "book/references.md", f"{REPORT_PAGE}.md",
        "notebooks/0[1-6]_*.ipynb",  # the six chapters, executed during the build
        "docs/ch0[1-6].md", "docs/notation.md",
        "course/README.md",  # the syllabus
        STUDENT_ASSIGNMENTS,  # never executed: the student copies have blanks to fill
    ]


# ----------------------------------------------------------------------------------------------- the report
def report_source(repo: Path = REPO) -> Path | None:
    """The committed report's Markdown (``docs/report/index.md`` or ``report.md``), or ``None`` while there is none."""
    for rel in REPORT_CANDIDATES:
        if (repo / rel).is_file():
            return repo / rel
    return None


def report_page_source(placeholder: str, repo: Path = REPO) -> str:
    """The text of the book's report page: the committed report included in place (its ``figures/`` links
    rewritten relative to it) when there is one, else ``placeholder`` (book/report.md: "not built yet")."""
    report = report_source(repo)
    if report is None:
        return placeholder
    rel = posixpath.relpath(report.relative_to(repo).as_posix(), posixpath.dirname(f"{REPORT_PAGE}.md"))
    return f"```{{include}} {rel}\n:relative-images:\n```\n"


# ------------------------------------------------------------------------------------------------ citations
def bibtex_entries(citations: dict[str, dict]) -> str:
    """BibTeX ``@misc`` entries, one per study, from the studies' ``citation.json`` (``navlab.papers.citation``).

    ``@misc`` because several studies lack authors, venue or year (the text we have does not give them): every
    field of ``@misc`` is optional, so the bibliography says only what is known, and the ``note`` says what not.
    """
    def esc(text: str) -> str:
        return str(text).replace("\\", "").replace("{", "").replace("}", "").replace("&", r"\&").replace("%", r"\%")

    out = []
    for key in sorted(citations):
        c = citations[key]
        fields = {"title": "{" + esc(c["title"]) + "}", "howpublished": esc(c.get("venue") or "")}
        if c.get("authors"):
            fields["author"] = " and ".join(esc(a) for a in c["authors"])
        if c.get("year") is not None:
            fields["year"] = str(c["year"])
        if c.get("doi"):
            fields["doi"] = esc(c["doi"])
        if c.get("note"):
            fields["note"] = esc(c["note"])
        body = ",\n".join(f"  {k} = {{{v}}}" for k, v in fields.items() if v)
        out.append(f"@misc{{{key},\n{body}\n}}\n")
    return "\n".join(out)


def write_bibliography(path: Path) -> Path:
    """Write every study's citation (``data/paper_tables/<study>/citation.json``) as BibTeX into ``path``:
    the book's citation keys are the study names (``{cite}`tu_juang_2023```)."""
    from navlab.papers import citation, studies

    text = bibtex_entries({s: citation(s) for s in studies()})
    if path.is_file() and path.read_text() == text:
        return path
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)  # atomic: a build reading it meanwhile (another test's tiny build) never sees half a file
    return path


# ------------------------------------------------------------------------------------ the Sphinx hooks
def instructor_only_target(docname: str) -> bool:
    """Whether a link target (a docname such as ``course/INSTRUCTORS``) is one of the paths only instructors
    hold (``navlab.course.release.INSTRUCTOR_ONLY``): the book, like the student release, leaves those out."""
    from navlab.course.release import INSTRUCTOR_ONLY

    for rel in INSTRUCTOR_ONLY:
        stem = rel[:-3] if rel.endswith(".md") else rel
        if docname == stem or docname.startswith(stem.rstrip("/") + "/"):
            return True
    return False


def setup_sphinx(app) -> None:
    """The book's three hooks (called from conf.py's ``setup``):

    * the report page (:data:`REPORT_PAGE`) shows docs/report/ once ``make report`` has written it, and until
      then says how to build it (:func:`report_page_source`);
    * a link to an instructor-only page (course/README.md links ``INSTRUCTORS.md``, which the student release
      leaves out, and so does the book) becomes its plain text, before MyST would report it as a broken link.
      Every other unresolved link still fails the build;
    * an ``index.html`` at the top of the HTML folder that forwards to the landing page (book/index.html).
    """
    from sphinx.transforms.post_transforms import SphinxPostTransform
    from sphinx import addnodes
    from sphinx.util import logging

    log = logging.getLogger("navlab_book")

    def report_page(app, docname: str, source: list[str]) -> None:
        if docname == REPORT_PAGE:
            source[0] = report_page_source(source[0])

    class InstructorOnlyLinks(SphinxPostTransform):
        default_priority = 8  # before MyST's resolver (9), which would warn "Unknown source document"

        def run(self, **kwargs) -> None:
            for node in list(self.document.findall(addnodes.pending_xref)):
                if node.get("reftype") == "myst" and node.get("refdomain") == "doc" \
                        and instructor_only_target(node["reftarget"]):
                    log.info(f"{self.env.docname}: link to instructor-only {node['reftarget']!r} shown as text")
                    node.replace_self(node[0].deepcopy())

    def landing_redirect(app, exception) -> None:
        # The root document is book/index (the source folder is the repository root), so Sphinx writes no
        # index.html at the top of the HTML folder; this one sends a visitor of the folder to the landing page.
        if exception is None and app.builder.format == "html":
            target = app.builder.get_target_uri(app.config.root_doc)
            (Path(app.outdir) / "index.html").write_text(
                f'<!DOCTYPE html>\n<html><head><meta charset="utf-8"><title>navlab</title>'
                f'<meta http-equiv="refresh" content="0; url={target}"></head>'
                f'<body><p><a href="{target}">The navlab book</a></p></body></html>\n')

    app.connect("source-read", report_page)
    app.add_post_transform(InstructorOnlyLinks)
    app.connect("build-finished", landing_redirect)


# ----------------------------------------------------------------------------------------------- the build
@dataclass
class BuildReport:
    html: Path
    budget: str
    release_s: float
    sphinx_s: float

    @property
    def seconds(self) -> float:
        return self.release_s + self.sphinx_s


def sphinx_command(html: Path, doctrees: Path, warnings: Path, cell_timeout: int, *, srcdir: Path = REPO,
                   overrides: dict[str, str] | None = None) -> list[str]:
    """``sphinx-build`` as the book runs it: book/conf.py, strict, so the build fails on any warning (a broken
    internal link, a missing citation, a notebook cell error), with every warning reported before it stops
    (``--keep-going``). ``srcdir`` and ``overrides`` (``-D name=value``) let a test build a tiny project with
    the same configuration."""
    settings = {"nb_execution_timeout": str(cell_timeout), **(overrides or {})}
    return [sys.executable, "-m", "sphinx", "-b", "html", "-c", str(BOOK), "-d", str(doctrees),
            "-W", "--keep-going", "-n",  # warnings are errors; nitpicky: every reference must resolve
            "-E", "-a",  # fresh environment and every page rewritten: a warning is never hidden by a cache
            "-j", "1",  # one process: the machine's other cores belong to the tests/trainings beside it
            "-w", str(warnings), *[a for k, v in settings.items() for a in ("-D", f"{k}={v}")], str(srcdir), str(html)]


def release_student_copies(out: Path, env: dict[str, str], release: Path | None = None) -> None:
    """``navlab course release --out OUT`` (otter assign + the leak check), keeping only what the book reads:
    the assignments' student copies and RELEASE.json. A failed release (a leak) fails the build.

    ``release``: a student release already written (``navlab course release``'s output; the tests build one per
    session for the release tests and the book) to take the student copies from instead of releasing again."""
    if out.exists():
        shutil.rmtree(out)
    if release is not None:
        if not (release / "RELEASE.json").is_file():
            raise FileNotFoundError(f"{release} is not a student release (no RELEASE.json)")
        shutil.copytree(release / "course" / "assignments", out / "course" / "assignments")
        shutil.copy2(release / "RELEASE.json", out / "RELEASE.json")
    else:
        subprocess.run([sys.executable, "-m", "navlab.course", "release", "--out", str(out)], cwd=REPO, env=env,
                       check=True)
    keep = {"course", "RELEASE.json"}
    for child in out.iterdir():
        if child.name not in keep:
            shutil.rmtree(child) if child.is_dir() else child.unlink()
    for child in (out / "course").iterdir():
        if child.name != "assignments":
            shutil.rmtree(child) if child.is_dir() else child.unlink()


def build_env(budget: str, base: dict[str, str] | None = None) -> dict[str, str]:
    """The build's environment: the chapters' budget, and no ``MPLBACKEND``, so each kernel uses the inline
    backend and the figures reach the page (``make test`` and the tests set Agg, which would show none)."""
    env = dict(os.environ if base is None else base)
    env["NAVLAB_BUDGET"] = budget
    env.pop("MPLBACKEND", None)
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


def build(budget: str = "smoke", cell_timeout: int = DEFAULT_CELL_TIMEOUT,
          base_env: dict[str, str] | None = None, release: Path | None = None) -> BuildReport:
    """Build the book into ``book/_build/html`` at ``budget``; raises ``subprocess.CalledProcessError`` when the
    release or Sphinx fails (Sphinx's warnings are in ``book/_build/warnings.log``). ``base_env`` (default: this
    process's environment) is what the release and the notebooks' kernels see, less ``MPLBACKEND``. ``release``:
    an existing student release to take the assignments' student copies from (default: release afresh)."""
    from navlab.budget import resolve_budget

    budget = resolve_budget(budget)  # an unknown budget fails here, with the valid ones, not in a notebook
    env = build_env(budget, base_env)
    html, doctrees, executed = BUILD / "html", BUILD / "doctrees", BUILD / "jupyter_execute"
    for stale in (html, doctrees, executed):  # a page left from an earlier build would hide a broken link
        if stale.exists():
            shutil.rmtree(stale)
    t0 = time.monotonic()
    release_student_copies(REPO / STUDENT_DIR, env, release)
    t1 = time.monotonic()
    cmd = sphinx_command(html, doctrees, BUILD / "warnings.log", cell_timeout)
    print("+ " + " ".join(cmd), flush=True)
    subprocess.run(cmd, cwd=REPO, env=env, check=True)
    report = BuildReport(html, budget, t1 - t0, time.monotonic() - t1)
    print(f"book built at budget {budget!r} in {report.seconds:.0f} s (student release {report.release_s:.0f} s, "
          f"sphinx {report.sphinx_s:.0f} s): {html / 'index.html'}", flush=True)
    return report


# ------------------------------------------------------------------------------- checks on the built HTML
class _Refs(HTMLParser):
    """Collects ``<a href>`` and ``<img src>`` values and every ``id``/``name`` anchor of one page."""

    def __init__(self) -> None:
        super().__init__()
        self.refs: list[tuple[str, str]] = []
        self.ids: set[str] = set()

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for key in ("id", "name") if tag == "a" else ("id",):
            if a.get(key):
                self.ids.add(a[key])
        if tag == "a" and a.get("href") is not None:
            self.refs.append(("href", a["href"]))
        elif tag == "img" and a.get("src") is not None:
            self.refs.append(("src", a["src"]))


def _parse(path: Path) -> _Refs:
    parser = _Refs()
    parser.feed(path.read_text(encoding="utf-8", errors="replace"))
    return parser


def internal_link_problems(html_dir: Path) -> list[str]:
    """Every relative ``<a href>`` / ``<img src>`` in ``html_dir/**/*.html`` whose target file does not exist, or
    whose ``#fragment`` names no ``id`` in the target page. Links with a scheme (``https:``, ``mailto:``,
    ``data:``) or a host (``//cdn``) are external and not checked. Returns one ``page: attr="value" (why)`` each."""
    html_dir = Path(html_dir)
    pages = sorted(html_dir.rglob("*.html"))
    anchors: dict[Path, set[str]] = {}
    problems: list[str] = []

    def ids_of(path: Path) -> set[str]:
        if path not in anchors:
            anchors[path] = _parse(path).ids
        return anchors[path]

    for page in pages:
        parsed = _parse(page)
        anchors.setdefault(page, parsed.ids)
        for attr, value in parsed.refs:
            parts = urlsplit(value.strip())
            if parts.scheme or parts.netloc:
                continue
            where = f"{page.relative_to(html_dir).as_posix()}: {attr}={value!r}"
            target = (page.parent / unquote(parts.path)).resolve() if parts.path else page
            if parts.path and not target.exists():
                problems.append(f"{where} (no file {target})")
                continue
            if target.is_dir():
                target = target / "index.html"
                if not target.exists():
                    problems.append(f"{where} (a folder without index.html)")
                    continue
            frag = unquote(parts.fragment)
            if frag and target.suffix == ".html" and frag not in ids_of(target):
                problems.append(f"{where} (no id {frag!r} in {target.name})")
    return problems


#: what an executed cell's error looks like in MyST-NB's HTML (an error output's CSS classes), and in any page
ERROR_MARKERS = ("Traceback", "output traceback", "Executing notebook failed")


def error_output_problems(html_dir: Path) -> list[str]:
    """Pages showing a traceback or an error output: ``page: marker`` for each."""
    problems = []
    for page in sorted(Path(html_dir).rglob("*.html")):
        text = page.read_text(encoding="utf-8", errors="replace")
        problems += [f"{page.relative_to(html_dir).as_posix()}: {m!r}" for m in ERROR_MARKERS if m in text]
    return problems


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python book/navlab_book.py", description="Build the course book into book/_build/html.")
    p.add_argument("--budget", default=os.environ.get("NAVLAB_BUDGET", "smoke"),
                   help="budget the chapters execute at (smoke: CI; quick: the published book)")
    p.add_argument("--cell-timeout", type=int, default=DEFAULT_CELL_TIMEOUT, help="seconds per notebook cell")
    args = p.parse_args(argv)
    try:
        build(args.budget, args.cell_timeout)
    except subprocess.CalledProcessError as err:
        log = BUILD / "warnings.log"
        print(f"book build failed: {' '.join(map(str, err.cmd[:4]))} ... exited {err.returncode}"
              + (f"; Sphinx's warnings: {log}" if log.exists() else ""), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
