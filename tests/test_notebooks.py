"""Notebook conventions: no committed outputs, one `parameters` cell reading the budget, no absolute paths."""

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted(p for p in (ROOT / "notebooks").glob("*.ipynb"))


def _cells(path):
    return json.loads(path.read_text())["cells"]


def test_there_are_notebooks():
    assert any(p.name.startswith("01_") for p in NOTEBOOKS)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_committed_without_outputs(path):
    for i, cell in enumerate(_cells(path)):
        if cell["cell_type"] == "code":
            assert not cell.get("outputs"), f"{path.name}: cell {i} has outputs; strip them"
            assert cell.get("execution_count") is None, f"{path.name}: cell {i} has an execution count"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_one_parameters_cell_reading_the_budget(path):
    cells = _cells(path)
    tagged = [i for i, c in enumerate(cells) if "parameters" in c.get("metadata", {}).get("tags", [])]
    assert len(tagged) == 1, f"{path.name}: expected exactly one cell tagged 'parameters', found {len(tagged)}"
    first_code = next(i for i, c in enumerate(cells) if c["cell_type"] == "code")
    assert tagged[0] == first_code, f"{path.name}: the parameters cell must be the first code cell"
    src = "".join(cells[tagged[0]]["source"])
    assert "NAVLAB_BUDGET" in src and "BUDGET" in src and "SEED" in src
    rest = "".join("".join(c["source"]) for c in cells[tagged[0] + 1:] if c["cell_type"] == "code")
    assert "resolve_budget" in rest, f"{path.name}: validate the budget with resolve_budget and print it"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_no_absolute_paths(path):
    for cell in _cells(path):
        src = "".join(cell["source"])
        assert not re.search(r"['\"](/home|/work|/tmp|/Users|[A-Z]:\\\\)", src), f"{path.name}: absolute path in {src[:80]!r}"
