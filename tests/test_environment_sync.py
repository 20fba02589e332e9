"""environment.yml (conda route) and pyproject.toml must list the same packages with the same floors."""

import re
try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
# conda-forge name -> PyPI name
CONDA_TO_PYPI = {"pytorch": "torch", "matplotlib-base": "matplotlib"}
# in environment.yml but not a Python package dependency of the kit
CONDA_ONLY = {"python", "pip"}


def _split(spec: str) -> tuple[str, str]:
    m = re.match(r"^\s*([A-Za-z0-9_.\-]+)\s*(?:\[[^\]]*\])?\s*(.*)$", spec)
    assert m, spec
    name = m.group(1).lower().replace("_", "-")
    floor = re.search(r">=\s*([0-9][0-9.]*)", m.group(2))
    return name, floor.group(1) if floor else ""


def _pyproject() -> dict[str, str]:
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())
    specs = list(data["project"]["dependencies"]) + list(data["project"]["optional-dependencies"]["test"])
    return dict(_split(s) for s in specs)


def _environment() -> dict[str, str]:
    env = yaml.safe_load((ROOT / "environment.yml").read_text())
    assert env["channels"][0] == "conda-forge" and "defaults" not in env["channels"]
    out: dict[str, str] = {}
    pip_section = None
    for dep in env["dependencies"]:
        if isinstance(dep, dict):
            pip_section = dep["pip"]
            continue
        name, floor = _split(dep)
        if name not in CONDA_ONLY:
            out[CONDA_TO_PYPI.get(name, name)] = floor
    assert pip_section is not None and pip_section[-1] == "-e .", "the pip: section must end in '-e .'"
    for dep in pip_section[:-1]:
        name, floor = _split(dep)
        out[name] = floor
    return out


def test_environment_yml_pins_python_311():
    env = yaml.safe_load((ROOT / "environment.yml").read_text())
    assert "python=3.11" in env["dependencies"]


def test_same_packages_and_floors():
    py, conda = _pyproject(), _environment()
    only_py = sorted(set(py) - set(conda))
    only_conda = sorted(set(conda) - set(py))
    assert not only_py, f"in pyproject.toml but not environment.yml: {only_py}"
    assert not only_conda, f"in environment.yml but not pyproject.toml: {only_conda}"
    floors = {k: (py[k], conda[k]) for k in py if py[k] != conda[k]}
    assert not floors, f"version floors differ (pyproject, environment.yml): {floors}"


def test_constraints_pin_torch_and_every_dependency():
    pins = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            name, _, version = line.partition("==")
            pins[name.lower().replace("_", "-")] = version
    assert pins.get("torch") == "2.13.0"
    missing = sorted(set(_pyproject()) - set(pins))
    assert not missing, f"dependencies without an exact pin in constraints.txt: {missing}"
