"""The pretrained-agent store every chapter uses: naming, saving, listing, loading, get-or-train.

Two sets of agents exist per chapter:

* **shipped** — ``data/pretrained/<chapter>/``, committed with the kit, produced by
  ``navlab train <chapter> --ship``. Only an explicit ``ship=True`` writes here, so a quick
  experiment can never replace the agents every notebook shows.
* **user-trained** — ``results/pretrained/<chapter>/`` (git-ignored; ``$NAVLAB_USER_PRETRAINED``
  overrides the root), where ``navlab train <chapter>`` writes by default.

Loaders look in the user folder first and fall back to the shipped one, agent by agent, and every
record says which set it came from (``record.source``); :func:`describe_set` gives the one line a
notebook prints.

Each agent is two files: ``<name>.zip`` (a Stable-Baselines3 model, saved without its replay or
rollout buffer) and ``<name>.json``, its record:

``command``          the project command that produced it (``navlab train ch03 --seed 0 ...``);
``seed``, ``budget``;
``algorithm``        the class name; ``algorithm_path`` its import path (``module:Class``), so an SB3
                     subclass of the kit's (a two-rate DDPG, SaferSAC) is re-imported on load;
``env_params``       the env parameters it was trained on (JSON);
``extra``            anything else the chapter records (training time, evaluation history, and
                     ``quality_floor`` = ``{"metric", "min", "episodes"}``, the floor a test holds
                     every shipped agent to).

:func:`load_pretrained` compares the record's ``env_params`` with the parameters the current code
would build the env with and refuses a mismatch with a message listing each difference, so a change
to an env can never silently run old agents on a new problem. :func:`save_pretrained` refuses to
replace an agent trained at a larger budget with one of a smaller budget unless ``force=True``.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import os
import re
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping

from navlab.budget import BUDGETS
from navlab.fileio import atomic_save, atomic_write_text, to_jsonable
from navlab.paths import REPO_ROOT, data_path

SOURCES = ("user", "shipped")
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$")


class PretrainedMismatchError(ValueError):
    """A pretrained agent was trained on env parameters that differ from the current ones."""


class PretrainedBudgetError(ValueError):
    """Saving would replace an agent of a larger budget with one of a smaller budget."""


class NotShippedError(RuntimeError):
    """An agent is needed that the kit does not ship at this budget, and training is switched off
    (:func:`no_training`, ``$NAVLAB_NO_TRAIN``)."""


#: ``NAVLAB_NO_TRAIN=1``: fly shipped agents only; an agent that would have to be trained raises :class:`NotShippedError`.
NO_TRAIN_ENV = "NAVLAB_NO_TRAIN"


def training_allowed() -> bool:
    """False under :func:`no_training` (``$NAVLAB_NO_TRAIN`` set to ``1``/``true``/``yes``)."""
    return os.environ.get(NO_TRAIN_ENV, "").strip().lower() not in {"1", "true", "yes"}


def check_training_allowed(chapter: str, name: str, budget: str) -> None:
    """Raise :class:`NotShippedError` naming the agent and the command that trains it when training is off.

    Every place that is about to train an agent calls this first (:func:`get_or_train` does)."""
    if not training_allowed():
        raise NotShippedError(
            f"{chapter}: agent {name!r} is not shipped at budget {budget!r} and training is off ({NO_TRAIN_ENV}=1); "
            f"`navlab train {chapter} --budget {budget} --ship` trains it")


@contextmanager
def no_training() -> Iterator[None]:
    """Inside: only the kit's shipped agents are used (the user's own folder is hidden behind an empty one)
    and any agent that would be trained raises :class:`NotShippedError` instead. The environment variables
    carry the switch into worker processes; both are restored on exit."""
    saved = {k: os.environ.get(k) for k in (NO_TRAIN_ENV, "NAVLAB_USER_PRETRAINED")}
    with tempfile.TemporaryDirectory(prefix="navlab-no-user-agents-") as empty:
        os.environ[NO_TRAIN_ENV] = "1"
        os.environ["NAVLAB_USER_PRETRAINED"] = empty
        try:
            yield
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v


def shipped_records_hash(chapter: str, budget: str) -> str:
    """SHA-256 over the records (``<name>.json``) of the agents ``chapter`` ships at ``budget``, in name order,
    and over the sweep results it ships for that budget (``data/sweeps/<chapter>_<what>_<budget>/*.json``, e.g.
    chapter 05's classifier fits at full): what a committed report built from them is checked against (empty set:
    the hash of nothing, so a chapter that ships no sweep results keeps the hash it had)."""
    h = hashlib.sha256()
    folder = shipped_dir(chapter)
    for path in sorted(folder.glob("*.json")) if folder.is_dir() else []:
        try:
            if json.loads(path.read_text()).get("budget") != budget:
                continue
        except json.JSONDecodeError:
            continue
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    sweeps = data_path("sweeps")
    for path in sorted(sweeps.glob(f"{chapter}_*_{budget}/*.json")) if sweeps.is_dir() else []:
        h.update(f"{path.parent.name}/{path.name}".encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


@dataclass(frozen=True)
class PretrainedRecord:
    """The JSON record beside one agent, plus where it was found."""

    name: str
    path: Path
    command: str
    seed: int
    budget: str
    algorithm: str
    algorithm_path: str
    env_params: dict[str, Any]
    extra: dict[str, Any]
    source: str


def _normalise(value: Any) -> Any:
    return to_jsonable(value)


def diff_params(recorded: Mapping[str, Any], current: Mapping[str, Any], prefix: str = "") -> list[str]:
    """Human-readable differences between two parameter trees (empty when equal)."""
    out: list[str] = []
    for key in sorted(set(recorded) | set(current)):
        where = f"{prefix}{key}"
        if key not in current:
            out.append(f"{where}: recorded {recorded[key]!r}, absent in current code")
        elif key not in recorded:
            out.append(f"{where}: absent in the record, current {current[key]!r}")
        elif isinstance(recorded[key], dict) and isinstance(current[key], dict):
            out += diff_params(recorded[key], current[key], prefix=f"{where}.")
        elif recorded[key] != current[key]:
            out.append(f"{where}: recorded {recorded[key]!r}, current {current[key]!r}")
    return out


def agent_name(*parts: Any) -> str:
    """An agent's file name from its parts: ``agent_name("dqn", "w050-050", "seed0") == "dqn_w050-050_seed0"``."""
    name = "_".join(str(p) for p in parts if str(p) != "")
    if not _NAME.match(name):
        raise ValueError(f"agent name {name!r} may hold only letters, digits, '_', '.' and '-'")
    return name


def shipped_dir(chapter: str) -> Path:
    """``data/pretrained/<chapter>/``: the agents that ship with the kit."""
    return data_path("pretrained", chapter)


def user_dir(chapter: str) -> Path:
    """``results/pretrained/<chapter>/`` (or ``$NAVLAB_USER_PRETRAINED/<chapter>``): the user's own agents."""
    root = os.environ.get("NAVLAB_USER_PRETRAINED")
    return (Path(root) if root else REPO_ROOT / "results" / "pretrained") / chapter


# kept for callers that want the shipped folder by its old name
pretrained_dir = shipped_dir


def _folder(chapter: str, source: str) -> Path:
    if source not in SOURCES:
        raise ValueError(f"source must be one of {', '.join(SOURCES)}, got {source!r}")
    return user_dir(chapter) if source == "user" else shipped_dir(chapter)


def read_record(path: str | Path, source: str = "shipped") -> PretrainedRecord:
    """The record of the agent at ``path`` (``.zip`` or ``.json``)."""
    path = Path(path)
    meta = json.loads(path.with_suffix(".json").read_text())
    algorithm = meta["algorithm"]
    return PretrainedRecord(
        name=path.stem,
        path=path.with_suffix(".zip"),
        command=meta["command"],
        seed=int(meta["seed"]),
        budget=meta["budget"],
        algorithm=algorithm,
        algorithm_path=meta.get("algorithm_path", f"stable_baselines3:{algorithm}"),
        env_params=meta["env_params"],
        extra=meta.get("extra", {}),
        source=source,
    )


def _records_in(folder: Path, source: str) -> dict[str, PretrainedRecord]:
    if not folder.is_dir():
        return {}
    return {p.stem: read_record(p, source) for p in sorted(folder.glob("*.json")) if p.with_suffix(".zip").exists()}


def list_pretrained(chapter: str, source: str = "any") -> list[PretrainedRecord]:
    """The agents of ``chapter``, sorted by name.

    ``source="any"`` (default) merges both sets, a user-trained agent hiding the shipped one of the
    same name; ``"user"`` or ``"shipped"`` lists one set.
    """
    if source == "any":
        merged = _records_in(shipped_dir(chapter), "shipped")
        merged.update(_records_in(user_dir(chapter), "user"))
        return [merged[k] for k in sorted(merged)]
    recs = _records_in(_folder(chapter, source), source)
    return [recs[k] for k in sorted(recs)]


def find_pretrained(chapter: str, name: str, source: str = "any") -> PretrainedRecord | None:
    """The record of agent ``name`` (user-trained first, else shipped), or ``None``."""
    sources = ("user", "shipped") if source == "any" else (source,)
    for src in sources:
        path = _folder(chapter, src) / f"{name}.json"
        if path.exists() and path.with_suffix(".zip").exists():
            return read_record(path, src)
    return None


def describe_set(chapter: str) -> str:
    """One line saying which agents a notebook uses: how many user-trained, how many shipped."""
    recs = list_pretrained(chapter)
    if not recs:
        return f"{chapter}: no pretrained agents (train them with `navlab train {chapter}`)"
    user = [r for r in recs if r.source == "user"]
    shipped = [r for r in recs if r.source == "shipped"]
    budgets = sorted({r.budget for r in recs}, key=BUDGETS.index)
    parts = []
    if user:
        parts.append(f"{len(user)} user-trained from {_rel(user_dir(chapter))}")
    if shipped:
        parts.append(f"{len(shipped)} shipped from {_rel(shipped_dir(chapter))}")
    return f"{chapter} agents: " + " + ".join(parts) + f" (budgets: {', '.join(budgets)})"


def _rel(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(REPO_ROOT))
    except ValueError:
        return str(path)


def _algorithm_path(model: Any) -> str:
    cls = type(model)
    return f"{cls.__module__}:{cls.__qualname__}"


def _import_algorithm(path: str) -> type:
    module, _, qual = path.partition(":")
    obj: Any = importlib.import_module(module)
    for part in qual.split("."):
        obj = getattr(obj, part)
    return obj


def save_pretrained(
    model: Any,
    chapter: str,
    name: str,
    *,
    command: str,
    seed: int,
    budget: str,
    env_params: Mapping[str, Any],
    extra: Mapping[str, Any] | None = None,
    ship: bool = False,
    force: bool = False,
) -> Path:
    """Save an SB3 ``model`` as agent ``name`` of ``chapter`` with its record; returns the ``.zip`` path.

    Args:
        ship: write into the shipped folder ``data/pretrained/<chapter>/`` instead of the user folder.
        force: allow replacing an agent trained at a larger budget.

    Raises:
        PretrainedBudgetError: an agent of the same name and a larger budget is in the way.
    """
    if budget not in BUDGETS:
        raise ValueError(f"budget must be one of {', '.join(BUDGETS)}, got {budget!r}")
    agent_name(name)  # validates
    folder = _folder(chapter, "shipped" if ship else "user")
    path = folder / f"{name}.zip"
    if path.with_suffix(".json").exists() and not force:
        old = read_record(path)
        if BUDGETS.index(old.budget) > BUDGETS.index(budget):
            raise PretrainedBudgetError(
                f"refusing to replace {_rel(path)} (trained at budget {old.budget!r}) with a "
                f"{budget!r}-budget agent; pass force=True (navlab train ... --force) if you mean it"
            )
    record = {
        "command": command,
        "seed": int(seed),
        "budget": budget,
        "algorithm": type(model).__name__,
        "algorithm_path": _algorithm_path(model),
        "env_params": _normalise(dict(env_params)),
        "extra": _normalise(dict(extra or {})),
    }
    atomic_save(lambda name: model.save(name, exclude=["replay_buffer", "rollout_buffer"]), path, ".zip")
    atomic_write_text(path.with_suffix(".json"), json.dumps(record, indent=2, sort_keys=True) + "\n")
    return path


def load_record_model(record: PretrainedRecord, current_env_params: Mapping[str, Any], env: Any | None = None) -> Any:
    """Load the model behind ``record`` after checking its env parameters."""
    diffs = diff_params(record.env_params, _normalise(dict(current_env_params)))
    if diffs:
        raise PretrainedMismatchError(
            f"pretrained agent {record.name!r} ({record.source}) was trained on other env parameters "
            "than the current code uses:\n  " + "\n  ".join(diffs) + f"\nretrain it with: {record.command}"
        )
    cls = _import_algorithm(record.algorithm_path)
    return cls.load(record.path, env=env, device="cpu")


def load_pretrained(chapter: str, name: str, current_env_params: Mapping[str, Any], env: Any | None = None,
                    source: str = "any") -> Any:
    """Load agent ``name`` of ``chapter`` (user-trained first, else shipped) after checking its env parameters.

    Raises:
        FileNotFoundError: no such agent in either set (the message says how to train it).
        PretrainedMismatchError: listing each parameter that differs.
    """
    record = find_pretrained(chapter, name, source)
    if record is None:
        raise FileNotFoundError(
            f"no pretrained agent {name!r} for {chapter} in {_rel(user_dir(chapter))} or "
            f"{_rel(shipped_dir(chapter))}; train it with `navlab train {chapter}`"
        )
    return load_record_model(record, current_env_params, env=env)


def get_or_train(
    chapter: str,
    name: str,
    *,
    env_params: Mapping[str, Any],
    train_fn: Callable[[], tuple[Any, Mapping[str, Any]]],
    budget: str,
    seed: int,
    command: str,
    env: Any | None = None,
    ship: bool = False,
    retrain: bool = False,
) -> tuple[Any, PretrainedRecord]:
    """The agent ``name``: loaded when a matching one exists at ``budget`` or larger, else trained and saved.

    Args:
        train_fn: ``() -> (model, extra)``; called only when no usable agent exists (or ``retrain``).
        ship: save a newly trained agent into the shipped folder.
    Returns:
        ``(model, record)``.
    """
    record = None if retrain else find_pretrained(chapter, name)
    if record is not None and BUDGETS.index(record.budget) >= BUDGETS.index(budget) \
            and not diff_params(record.env_params, _normalise(dict(env_params))):
        return load_record_model(record, env_params, env=env), record
    check_training_allowed(chapter, name, budget)
    model, extra = train_fn()
    path = save_pretrained(model, chapter, name, command=command, seed=seed, budget=budget,
                           env_params=env_params, extra=extra, ship=ship, force=retrain)
    return model, read_record(path, "shipped" if ship else "user")
