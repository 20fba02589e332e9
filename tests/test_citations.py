"""Every chapter carries its study's full citation, and no link points outside the repository."""

import json
import re
from pathlib import Path

import pytest

from navlab.experiments import available
from navlab.papers import citation, citation_text, sources, studies
from navlab.paths import REPO_ROOT

EXPS = list(available().values())


def _notebook_text(chapter: str) -> str:
    [nb] = sorted((REPO_ROOT / "notebooks").glob(f"{chapter[2:]}_*.ipynb"))
    return "\n".join("".join(c["source"]) for c in json.loads(nb.read_text())["cells"])


@pytest.mark.parametrize("exp", EXPS, ids=[e.name for e in EXPS])
def test_notebook_and_docs_carry_the_full_citation(exp):
    title = citation(exp.study)["title"]
    assert citation_text(exp.study) in _notebook_text(exp.name).replace("\n", " ")
    assert title in (REPO_ROOT / "docs" / f"{exp.name}.md").read_text()


@pytest.mark.parametrize("study", studies())
def test_sources_name_the_full_citation(study):
    assert set(sources(study)["paper"]) == {citation_text(study)}
    c = citation(study)
    assert c["title"] and isinstance(c["authors"], list)
    assert c["doi"] is None or re.fullmatch(r"10\.\d{4,}/\S+", c["doi"])


#: What a student's clone cannot follow: a reference to something outside the repository.
OUTSIDE = {
    "a web link": r"https?://",
    "the shared papers folder": r"(?:\.\./)+shared\b|\bshared/papers\b|shared papers folder",
    "a file of the shared papers folder": r"\b\d{3}_[0-9a-f]{16}\.txt\b",
    "an absolute path": r"(?<![\w.:/~-])/(?:work|home|tmp|Users|mnt|root|opt|srv)/",
    "a home-relative path": r"(?<![\w/])~/",
    "a Markdown link up and out": r"\]\((?!#)[^)]*\.\./",
}


def outside_references(text: str) -> list[str]:
    """The kinds of :data:`OUTSIDE` reference that ``text`` holds (empty: it points nowhere outside)."""
    return [what for what, pattern in OUTSIDE.items() if re.search(pattern, text)]


def _student_texts() -> list[Path]:
    """What a class clones and reads: the notebooks, the docs (chapters, notation) and the paper tables."""
    texts = sorted((REPO_ROOT / "notebooks").glob("*.ipynb")) + sorted((REPO_ROOT / "docs").rglob("*.md"))
    return texts + sorted((REPO_ROOT / "data" / "paper_tables").rglob("*.csv")) + [REPO_ROOT / "data" / "paper_tables" / "README.md"]


def test_no_notebook_or_doc_points_outside_the_repository():
    bad = [f"{path.relative_to(REPO_ROOT)}: {what}" for path in _student_texts() for what in outside_references(path.read_text())]
    assert not bad, bad


@pytest.mark.parametrize("text, kind", [
    ("The kit's copy of the full text: `000_4cf8eebdf2c5ba05.txt` in the shared papers folder.", "the shared papers folder"),
    ("(`shared/papers/000_4cf8eebdf2c5ba05.txt`; no DOI given)", "the shared papers folder"),
    ("The papers are in `../shared/papers/` (index: `README.md` there).", "the shared papers folder"),
    ("full text `004_fdfdc9867f6439ae.txt`", "a file of the shared papers folder"),
    ("log `/work/logs/ch03_full.log`", "an absolute path"),
    ("open ~/navlab/notes.md", "a home-relative path"),
    ("see https://example.org/paper.pdf", "a web link"),
    ("[the paper](../../papers/a.pdf)", "a Markdown link up and out"),
])
def test_the_outside_check_catches_each_kind(text, kind):
    assert kind in outside_references(text)


def test_the_outside_check_passes_what_stays_inside():
    inside = ("Citation: Tu & Juang (2023). doi:10.3390/act12020057. Loaded from `data/paper_tables/tu_juang_2023/`; "
              "paths via `navlab.paths.data_path(\"maps\", \"cliff_world.txt\")`; see [the notation](#notation), "
              "`docs/notation.md`, units m/s, a ratio 1/Z, the GitHub repository Sukb24/SaferSAC.")
    assert outside_references(inside) == []


def test_every_notebook_says_how_to_obtain_its_study():
    for nb in sorted((REPO_ROOT / "notebooks").glob("*.ipynb")):
        text = "\n".join("".join(c["source"]) for c in json.loads(nb.read_text())["cells"])
        assert re.search(r"\*\*Getting the (paper|text):\*\*", text), f"{nb.name}: say how a student obtains the paper"
