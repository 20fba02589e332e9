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


def test_no_link_points_outside_the_repository():
    texts = [p for p in (REPO_ROOT / "notebooks").glob("*.ipynb")] + list((REPO_ROOT / "docs").glob("*.md"))
    texts += list((REPO_ROOT / "data" / "paper_tables").rglob("*.csv"))
    bad = []
    for path in texts:
        text = path.read_text()
        for pattern in (r"https?://", r"\.\./shared", r"\]\((?!#)[^)]*\.\./"):
            if re.search(pattern, text):
                bad.append(f"{path.relative_to(REPO_ROOT)}: {pattern}")
    assert not bad, bad
