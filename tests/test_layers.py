"""The layers of ``shared/architecture.md``, checked on the source: every ``import`` statement of
every module under ``src/navlab`` (lazy imports inside functions and ``TYPE_CHECKING`` blocks
included) is parsed with ``ast`` and must point at its own layer or one below.

    5 face        cli, report, __main__           everything below
    4 classroom   widgets, exercises, course      experiments, plotting, agents, vision, envs, core
    3 studies     experiments                     plotting, agents, vision, envs, core
    2 figures     plotting                        envs, core
    2 algorithms  agents, vision                  envs, core
    1 simulators  envs                            core
    0 core        budget, seeding, paths, ...     nothing of navlab above it

A second rule cuts across the layers: no module of chapter NN imports a module of chapter MM (the
chapter of a module is the ``chNN`` of its file or package name: ``experiments/ch05_train.py`` and
``envs/aero/ch06.py`` belong to chapters 05 and 06; ``envs/aero/forest.py`` to none). What two chapters
share moves down into a chapter-neutral module.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = SRC / "navlab"

CORE = {"navlab", "navlab.budget", "navlab.seeding", "navlab.paths", "navlab.papers", "navlab.pretrained",
        "navlab.metrics", "navlab.sweep", "navlab.claims", "navlab.fileio", "navlab.evalcache", "navlab.nbexec"}
#: top-level part of navlab -> layer name
LAYER_OF = {
    **{name: "core" for name in CORE},
    "navlab.envs": "envs",
    "navlab.agents": "algorithms", "navlab.vision": "algorithms",
    "navlab.plotting": "figures",
    "navlab.experiments": "studies",
    "navlab.widgets": "classroom", "navlab.exercises": "classroom", "navlab.course": "classroom",
    "navlab.cli": "face", "navlab.report": "face", "navlab.__main__": "face",
}
#: layer -> the layers it may import from (its own included)
ALLOWED = {
    "core": {"core"},
    "envs": {"envs", "core"},
    "algorithms": {"algorithms", "envs", "core"},
    "figures": {"figures", "envs", "core"},
    "studies": {"studies", "figures", "algorithms", "envs", "core"},
    "classroom": {"classroom", "studies", "figures", "algorithms", "envs", "core"},
    "face": {"face", "classroom", "studies", "figures", "algorithms", "envs", "core"},
}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def layer_of(module: str) -> str | None:
    """The layer of a dotted navlab module name (``None`` when no layer claims it)."""
    if module == "navlab":
        return "core"
    parts = module.split(".")
    for k in range(len(parts), 1, -1):
        key = ".".join(parts[:k])
        if key in LAYER_OF and key != "navlab":
            return LAYER_OF[key]
    return None


def navlab_imports(source: str, module: str, is_package: bool) -> list[tuple[int, str]]:
    """``(line, imported module)`` for every import of a navlab module in ``source``.

    ``from navlab.x import y`` counts as importing ``navlab.x.y`` when that could be a module (the
    layer is decided by the longest known prefix, so it makes no difference for layers); relative
    imports are resolved against ``module``.
    """
    out: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.split(".")[0] == "navlab"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".") if is_package else module.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "navlab":
                continue
            out.append((node.lineno, target))
            out += [(node.lineno, f"{target}.{a.name}") for a in node.names if a.name != "*"]
    return out


def all_modules() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


def violations(paths: list[Path], forbidden_for: dict[str, set[str]] | None = None) -> list[str]:
    """Every import that breaks the layer rules, as ``file:line: module (layer) imports x (layer)``."""
    bad = []
    for path in paths:
        mod = module_name(path)
        layer = layer_of(mod)
        allowed = ALLOWED[layer] if layer else set()
        for line, target in navlab_imports(path.read_text(), mod, path.name == "__init__.py"):
            target_layer = layer_of(target)
            if target_layer is None:
                continue  # e.g. ``from navlab import budget``: the alias, checked as navlab.budget
            if target_layer not in allowed:
                bad.append(f"{path.relative_to(SRC)}:{line}: {mod} ({layer}) imports {target} ({target_layer})")
    return bad


CHAPTER_PART = re.compile(r"^ch(\d{2})(?:_|$)")


def chapter_of(module: str) -> str | None:
    """The chapter (``"04"``) of a dotted navlab module name, from its first ``chNN`` / ``chNN_*`` part after
    ``navlab``; ``None`` for a chapter-neutral module (``navlab.envs.aero.forest``, ``navlab.experiments``)."""
    for part in module.split(".")[1:]:
        m = CHAPTER_PART.match(part)
        if m:
            return m.group(1)
    return None


def chapter_violations(sources: list[tuple[str, str, bool]]) -> list[str]:
    """Every import of another chapter's module, as ``module:line imports target (chapter MM)``.

    ``sources``: ``(module name, source text, is_package)``. ``from navlab.experiments import ch04`` counts
    (its target ``navlab.experiments.ch04`` is chapter 04's); a chapter-neutral module may import any chapter.
    """
    bad = []
    for mod, source, is_pkg in sources:
        own = chapter_of(mod)
        if own is None:
            continue
        for line, target in navlab_imports(source, mod, is_pkg):
            other = chapter_of(target)
            if other is not None and other != own:
                bad.append(f"{mod}:{line} (chapter {own}) imports {target} (chapter {other})")
    return sorted(set(bad))


def test_every_module_has_a_layer():
    unknown = [module_name(p) for p in all_modules() if layer_of(module_name(p)) is None]
    assert not unknown, (f"modules no layer claims (add them to LAYER_OF in tests/test_layers.py and to "
                         f"shared/architecture.md): {unknown}")


def test_envs_import_nothing_above_the_simulators():
    """The issue's rule: no module in navlab.envs imports plotting, agents, experiments, widgets or
    course (nor anything else above core)."""
    envs = [p for p in all_modules() if module_name(p).startswith("navlab.envs")]
    assert len(envs) >= 10  # the walk really found the env modules
    forbidden = ("navlab.plotting", "navlab.agents", "navlab.experiments", "navlab.widgets", "navlab.course",
                 "navlab.exercises", "navlab.vision", "navlab.cli", "navlab.report")
    bad = []
    for path in envs:
        for line, target in navlab_imports(path.read_text(), module_name(path), path.name == "__init__.py"):
            if target.startswith(forbidden) or target in forbidden:
                bad.append(f"{path.relative_to(SRC)}:{line} imports {target}")
    assert not bad, "navlab.envs must not import higher layers (a simulator draws itself):\n" + "\n".join(bad)


@pytest.mark.parametrize("layer", sorted(ALLOWED))
def test_layer_imports_only_from_below(layer):
    paths = [p for p in all_modules() if layer_of(module_name(p)) == layer]
    bad = violations(paths)
    assert not bad, f"imports that break shared/architecture.md's layers ({layer}):\n" + "\n".join(bad)


def test_experiments_never_import_widgets_or_course():
    paths = [p for p in all_modules() if module_name(p).startswith("navlab.experiments")]
    bad = [v for v in violations(paths) if any(k in v.split(" imports ")[1] for k in
                                                ("navlab.widgets", "navlab.course", "navlab.exercises"))]
    assert paths and not bad, "\n".join(bad)


def test_no_chapter_imports_another_chapter():
    """shared/architecture.md: chapter NN never imports chapter MM (``exercises/ch03`` reading ``experiments/ch04``
    ties one chapter's exercises to another's study); what they share belongs in a chapter-neutral module."""
    paths = all_modules()
    sources = [(module_name(p), p.read_text(), p.name == "__init__.py") for p in paths]
    assert sum(chapter_of(m) is not None for m, _, _ in sources) >= 20  # the walk really found the chapter modules
    bad = chapter_violations(sources)
    assert not bad, "a chapter imports another chapter's module:\n" + "\n".join(bad)


# ------------------------------------------------------------------- the checker itself can fail
@pytest.mark.parametrize("module, source, expected", [
    ("navlab.envs.toy", "from navlab.plotting.ch01 import plot_grid\n", "navlab.plotting.ch01"),
    ("navlab.envs.toy", "def render():\n    import navlab.plotting as p\n", "navlab.plotting"),
    ("navlab.envs.toy", "if TYPE_CHECKING:\n    from navlab.agents import tabular\n", "navlab.agents"),
    ("navlab.envs.usv.toy", "from ...plotting import ch04\n", "navlab.plotting"),
    ("navlab.envs", "from .. import experiments\n", "navlab.experiments"),
    ("navlab.budget", "from navlab.envs import GridWorld\n", "navlab.envs"),
    ("navlab.experiments.toy", "from navlab.widgets.ch01 import panel\n", "navlab.widgets.ch01"),
    ("navlab.plotting.toy", "from navlab.agents.tabular import q_learning\n", "navlab.agents.tabular"),
])
def test_checker_rejects_a_wrong_import(module, source, expected):
    is_pkg = module == "navlab.envs"
    targets = [t for _, t in navlab_imports(source, module, is_pkg)]
    assert any(t == expected or t.startswith(expected + ".") for t in targets), targets
    layer, target_layer = layer_of(module), layer_of(expected)
    assert target_layer not in ALLOWED[layer], (module, expected)


def test_checker_accepts_allowed_imports():
    src = "from navlab.envs.radio import Scene\nfrom navlab import paths\nimport numpy\n"
    targets = [t for _, t in navlab_imports(src, "navlab.plotting.toy", False)]
    assert {layer_of(t) for t in targets} - {None} <= ALLOWED["figures"]


@pytest.mark.parametrize("module, source", [
    ("navlab.exercises.ch03", "from navlab.experiments.ch04 import sb3_gae\n"),
    ("navlab.exercises.ch03", "def check():\n    from navlab.experiments import ch04\n    return ch04.sb3_gae\n"),
    ("navlab.widgets.ch02", "import navlab.experiments.ch06 as E\n"),
    ("navlab.experiments.ch05_train", "from .ch04 import PPOBatch\n"),
    ("navlab.experiments.ch06", "if TYPE_CHECKING:\n    from navlab.plotting.ch02 import training_curves\n"),
])
def test_chapter_rule_catches_an_import_of_another_chapter(module, source):
    [flagged] = {v.split(" imports ")[0] for v in chapter_violations([(module, source, False)])}
    assert flagged.startswith(module + ":")


@pytest.mark.parametrize("module, source", [
    ("navlab.experiments.ch06", "from navlab.experiments.ch06_train import train_agent\n"),  # its own helpers
    ("navlab.experiments.ch06", "from navlab.envs.aero.ch06 import CURRICULUM\n"),  # its own env, a layer below
    ("navlab.widgets.ch02", "from navlab.experiments import ch02\nfrom navlab.envs.aero import World\n"),
    ("navlab.experiments", "from navlab.experiments import ch04, ch05\n"),  # chapter-neutral: the registry
    ("navlab.exercises.ch03", "from navlab.agents.sb3 import internals\n"),
])
def test_chapter_rule_accepts_own_chapter_and_neutral_imports(module, source):
    assert chapter_violations([(module, source, False)]) == []


def test_chapter_of_reads_file_and_package_names():
    assert chapter_of("navlab.experiments.ch05_train") == "05"
    assert chapter_of("navlab.envs.aero.ch06") == "06"
    assert chapter_of("navlab.experiments.ch04.cache") == "04"
    assert chapter_of("navlab.envs.aero.forest") is None and chapter_of("navlab.experiments") is None
    assert chapter_of("navlab.agents.sb3.chunked") is None  # "ch" followed by letters is no chapter
