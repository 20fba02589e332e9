"""What the training-graded assignments (A3, A4) share: the rule that grades a student's training
result over seeds (:class:`TrainingTarget`, a :func:`navlab.claims.above` decision on per-seed
scores), and the check that an answer is the student's own code, not the kit's
(:func:`own_code_problems`)."""

from __future__ import annotations

import inspect
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from navlab import claims as C

__all__ = ["TrainingTarget", "own_code_problems"]


@dataclass(frozen=True)
class TrainingTarget:
    """"Your agent beats the threshold over seeds", decided by the kit's noise rule.

    Each of ``seeds`` trains one agent with the assignment's grading settings; each agent gets one
    score (a mean return over fixed evaluation episodes). The target is met when
    :func:`navlab.claims.above` says ``yes``: the whole range mean ± std (sample std over seeds)
    lies above ``threshold``. One lucky seed cannot pass: a high mean with a large spread is
    ``undetermined``, and fewer than ``len(seeds)`` scores are refused.

    Attributes:
        threshold: the score to beat (the return's units; chosen well above the random policy's
            score and well below what the worked solution reaches, see the assignment).
        seeds: the training seeds the grade uses.
        what: a name for the score, for the evidence text.
    """

    threshold: float
    seeds: tuple[int, ...] = (0, 1, 2)
    what: str = "mean evaluation return per seed"

    def decide(self, scores: Sequence[float]) -> C.Decision:
        """The :func:`navlab.claims.above` decision on one score per seed (NaN counts as a failed seed)."""
        arr = np.asarray(list(scores), dtype=float)
        if arr.size != len(self.seeds):
            raise ValueError(f"need one score per seed ({len(self.seeds)}), got {arr.size}")
        if not np.isfinite(arr).all():
            return C.Decision("no", f"rule: {self.what} above {self.threshold:g} over {len(self.seeds)} seeds; "
                                    f"a seed gave a non-finite score ({arr.tolist()})")
        return C.above(arr, self.threshold, name=self.what)

    def grade(self, train: Callable[[Any, int], Any], settings: Any,
              score: Callable[[Any], Any]) -> tuple[list[float], C.Decision]:
        """Train ``train(settings, seed)`` once per seed, score each agent and decide the target.

        ``train`` returns the trained network, or a tuple whose first item is it; ``score(net)`` gives its
        evaluation returns (their mean is the seed's score). Returns ``(scores, decision)``."""
        import torch

        torch.set_num_threads(1)
        scores = []
        for seed in self.seeds:
            out = train(settings, int(seed))
            net = out[0] if isinstance(out, tuple) else out
            scores.append(float(np.mean(score(net))))
        return scores, self.decide(scores)

    def met(self, scores: Sequence[float]) -> bool:
        return self.decide(scores).holds == "yes"

    def describe(self) -> str:
        return (f"{self.what} over seeds {list(self.seeds)}: mean − std above {self.threshold:g} "
                "(navlab.claims.above)")


def own_code_problems(fn: Callable[..., Any] | type, banned: Sequence[str] = (), *, kit_calls: bool = False) -> list[str]:
    """Why ``fn`` is not the student's own code, if it is not (empty list: it is).

    Refused: a function or class defined in a module of the kit (``navlab...``), in
    Stable-Baselines3 or in CleanRL (assigning the kit's reference is not an answer), and a body
    whose source names Stable-Baselines3, the kit (unless ``kit_calls``: a training loop may call
    the assignment's helpers in ``navlab.course``) or any string of ``banned`` (e.g. a reference
    function's name). A function whose source cannot be read is refused too.
    """
    problems = []
    module = getattr(inspect.getmodule(fn), "__name__", "") or ""
    name = getattr(fn, "__name__", repr(fn))
    if module.split(".")[0] in ("navlab", "stable_baselines3", "cleanrl"):
        problems.append(f"{name} is the kit's or a library's ({module}), not your own code")
        return problems
    for ref, where in _kit_globals(fn):
        if not (kit_calls and where.startswith("navlab.course")):
            problems.append(f"{name} uses {ref} from {where}: write it yourself")
    try:
        source = inspect.getsource(fn)
    except (OSError, TypeError):
        return [f"the source of {name} cannot be read: define it in a notebook cell"]
    for word in (*(() if kit_calls else ("navlab",)), "stable_baselines3", *banned):
        if word in source:
            problems.append(f"{name} calls {word!r}: write it yourself")
    return problems


def _kit_globals(fn: Any) -> list[tuple[str, str]]:
    """``(name, module)`` of each global that ``fn`` (or a method of a class, or a nested function)
    refers to and that comes from the kit or Stable-Baselines3 (e.g. a reference imported in another cell)."""
    codes, found = [], []
    if inspect.isclass(fn):
        funcs = [v for v in vars(fn).values() if inspect.isfunction(v)]
    else:
        funcs = [fn] if hasattr(fn, "__code__") else []
    for f in funcs:
        stack = [f.__code__]
        while stack:
            code = stack.pop()
            codes.append((code, f.__globals__))
            stack.extend(c for c in code.co_consts if inspect.iscode(c))
    for code, glob in codes:
        for ref in code.co_names:
            if ref not in glob:
                continue
            obj = glob[ref]
            where = obj.__name__ if inspect.ismodule(obj) else getattr(inspect.getmodule(obj), "__name__", "") or ""
            if where.split(".")[0] in ("navlab", "stable_baselines3", "cleanrl") and (ref, where) not in found:
                found.append((ref, where))
    return found
