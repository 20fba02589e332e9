"""binder/ (what repo2docker reads for mybinder.org or a BinderHub) names the versions CI tests."""

from __future__ import annotations

import re
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
BINDER = ROOT / "binder"


def _pins(text: str) -> dict[str, str]:
    """``name==version`` lines of a requirements/constraints file (local labels such as ``+cpu`` dropped)."""
    pins = {}
    for line in text.splitlines():
        m = re.match(r"^\s*([A-Za-z0-9_.\-]+)(?:\[[^\]]*\])?\s*==\s*([^\s;#+]+)", line)
        if m:
            pins[m.group(1).lower().replace("_", "-")] = m.group(2)
    return pins


def _binder_problems(requirements: str, post_build: str, runtime: str, constraints: str, requires_python: str) -> list[str]:
    problems = []
    tested = _pins(constraints)
    for name, version in _pins(requirements).items():
        if tested.get(name) != version:
            problems.append(f"binder pins {name}=={version}, constraints.txt has {tested.get(name)}")
    if not re.search(r"^-c\s+\.\./constraints\.txt\s*$", requirements, re.M):
        problems.append("binder/requirements.txt does not constrain every package with -c ../constraints.txt")
    if "torch" not in _pins(requirements) or "download.pytorch.org/whl/cpu" not in requirements:
        problems.append("binder/requirements.txt must pin PyTorch's CPU wheel")
    if not re.search(r"pip install .*-c constraints\.txt .*-e ", post_build):
        problems.append("binder/postBuild must install the kit editable with -c constraints.txt")
    m = re.match(r"python-(\d+)\.(\d+)", runtime.strip())
    floor = re.search(r">=\s*(\d+)\.(\d+)", requires_python)
    if not m or not floor or tuple(map(int, m.groups())) < tuple(map(int, floor.groups())):
        problems.append(f"binder/runtime.txt {runtime.strip()!r} is not a Python the kit supports ({requires_python})")
    return problems


def _real() -> tuple[str, str, str, str, str]:
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    return ((BINDER / "requirements.txt").read_text(), (BINDER / "postBuild").read_text(),
            (BINDER / "runtime.txt").read_text(), (ROOT / "constraints.txt").read_text(),
            pyproject["project"]["requires-python"])


def test_binder_names_the_tested_versions():
    assert _binder_problems(*_real()) == []
    assert (BINDER / "postBuild").stat().st_mode & 0o111, "postBuild must be executable"


def test_check_catches_a_drifted_pin_and_a_missing_constraint():
    req, post, runtime, constraints, py = _real()
    drifted = req.replace("torch==2.13.0+cpu", "torch==2.12.0+cpu")
    assert any("torch==2.12.0" in p for p in _binder_problems(drifted, post, runtime, constraints, py))
    loose = req.replace("-c ../constraints.txt", "")
    assert any("-c ../constraints.txt" in p for p in _binder_problems(loose, post, runtime, constraints, py))
    assert any("postBuild" in p for p in _binder_problems(req, "pip install -e .", runtime, constraints, py))
    assert any("runtime.txt" in p for p in _binder_problems(req, post, "python-3.8", constraints, py))
