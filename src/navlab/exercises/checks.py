"""What the chapters' exercise checks share: soundness guards and the one GAE / advantage checker.

Two rules make a check *sound* (issue #22):

1. **It never hands over the reference.** On a wrong answer a check says where and in which
   direction the answer is off (:func:`direction`), never the reference number, which a student
   could paste back as a constant.
2. **It grades the student's code, not the kit's.** :func:`reject_kit_answer` refuses a function that
   is, or visibly calls, the kit's own or SB3's implementation (``navlab.*``, ``stable_baselines3.*``:
   e.g. :func:`navlab.agents.sb3.reference.sb3_gae`, or ``lambda *a: sb3_gae(*a)[0]``), or that reads a
   batch's ``sb3_*`` fields (the reference numbers a fixed batch carries). It reads the function's
   code, its defaults, closures and the globals it names, and the student's own helpers it calls:
   a guard against the obvious shortcuts, not a sandbox.

:func:`check_advantages` is the GAE checker both chapter 03 (A2C's advantages, λ = 1) and chapter 04
(GAE) use: the student's function against SB3's ``RolloutBuffer`` (:func:`navlab.agents.sb3.reference.sb3_gae`)
on fixed rollouts.
"""

from __future__ import annotations

import functools
import inspect
import types
from typing import Any, Callable, Iterable, Sequence

import numpy as np

#: top-level packages whose objects are not a student's answer
KIT_PACKAGES = ("navlab", "stable_baselines3")


def _kit_origin(obj: Any) -> str | None:
    """The kit module ``obj`` comes from (a module, function, class or instance of ``KIT_PACKAGES``), else ``None``."""
    if isinstance(obj, types.ModuleType):
        name = obj.__name__
    elif isinstance(obj, (types.FunctionType, types.BuiltinFunctionType, type, functools.partial, types.MethodType)):
        name = getattr(obj, "__module__", None) or ""
    else:
        return None  # data (arrays, numbers, dicts): a student may use the kit's data
    return name if name.split(".")[0] in KIT_PACKAGES else None


def _kit_use(fn: Any, seen: set[int], depth: int = 0) -> str | None:
    """How ``fn`` is, or uses, the kit's code (a short description), or ``None``."""
    if id(fn) in seen or depth > 6:
        return None
    seen.add(id(fn))
    if isinstance(fn, functools.partial):
        return _kit_use(fn.func, seen, depth + 1) or next(
            (u for a in (*fn.args, *fn.keywords.values()) if (u := _kit_use(a, seen, depth + 1))), None)
    if isinstance(fn, types.MethodType):
        return _kit_use(fn.__func__, seen, depth + 1) or (
            f"a method of {type(fn.__self__).__name__}" if _kit_origin(type(fn.__self__)) else None)
    origin = _kit_origin(fn)
    if origin is not None:
        return f"{getattr(fn, '__qualname__', getattr(fn, '__name__', repr(fn)))} from {origin}"
    fn = inspect.unwrap(fn) if callable(fn) else fn
    code = getattr(fn, "__code__", None)
    if code is None:
        call = getattr(type(fn), "__call__", None)  # a callable object: judge its class's __call__
        return _kit_use(call, seen, depth + 1) if isinstance(call, types.FunctionType) else None
    names: set[str] = set()
    stack = [code]
    while stack:
        c = stack.pop()
        names.update(c.co_names)
        # a module named in a string (``__import__("navlab...")``, ``importlib.import_module``) counts as an import
        names.update(k for k in c.co_consts if isinstance(k, str) and " " not in k and k.split(".")[0] in KIT_PACKAGES)
        stack += [k for k in c.co_consts if isinstance(k, types.CodeType)]
    for n in sorted(names):
        if n.startswith("sb3_"):
            return f"the reference field .{n}"
        if n.split(".")[0] in KIT_PACKAGES and "." in n or n in KIT_PACKAGES:
            return f"an import of {n}"
    g = getattr(fn, "__globals__", {})
    referenced = [g[n] for n in sorted(names) if n in g]
    referenced += [c.cell_contents for c in (getattr(fn, "__closure__", None) or ()) if _has_contents(c)]
    referenced += list(getattr(fn, "__defaults__", None) or ()) + list((getattr(fn, "__kwdefaults__", None) or {}).values())
    for obj in referenced:
        if (u := _kit_origin(obj)) is not None:
            return f"{getattr(obj, '__qualname__', getattr(obj, '__name__', type(obj).__name__))} from {u}"
        if isinstance(obj, (types.FunctionType, functools.partial, types.MethodType)):
            if (u := _kit_use(obj, seen, depth + 1)) is not None:
                return u
    return None


def _has_contents(cell: Any) -> bool:
    try:
        cell.cell_contents
    except ValueError:  # an empty cell (a name bound later)
        return False
    return True


def reject_kit_answer(fn: Any, what: str = "your answer") -> None:
    """Raise ``AssertionError`` when ``fn`` is, or calls, the kit's own or SB3's implementation, or reads a
    batch's ``sb3_*`` reference fields (see the module docstring). The message never contains a number."""
    use = _kit_use(fn, set())
    if use is not None:
        raise AssertionError(f"{what} must be your own code: it uses {use}. Write the computation yourself "
                             "(NumPy is fine); the check compares it with SB3's.")


def close(got: float, want: float, rtol: float, floor: float = 1e-6) -> bool:
    """``got`` is finite and within ``rtol`` (relative to ``max(|want|, floor)``) of ``want``."""
    return bool(np.isfinite(got) and abs(got - want) <= rtol * max(abs(want), floor))


def direction(got: float, want: float) -> str:
    """How ``got`` is off from ``want`` without saying ``want``: "too high (by a factor of 3.2)", "too low (...)"."""
    side = "too high" if got > want else "too low"
    ratio = got / want if want else float("inf")
    size = f"by a factor of {ratio:.1f}" if ratio > 2 or 0 < ratio < 0.5 else (
        "with the wrong sign" if ratio < 0 else "by less than a factor of 2")
    return f"{side} ({size})"


def as_float(value: Any, what: str) -> float:
    """``float(value)``, or ``AssertionError`` naming ``what`` when it is not a number."""
    try:
        return float(value)
    except (TypeError, ValueError) as err:
        raise AssertionError(f"{what} must be a number, got {type(value).__name__}") from err


# --------------------------------------------------------------------------- GAE / advantages
#: a rollout case: ``(rewards, values, episode_starts, last_values, last_dones, gamma, lam)``, arrays (T, n_envs)
#: except the last values and dones (n_envs,)
Case = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, float]


def random_rollouts(seed: int, shapes: Sequence[tuple[int, int, float]]) -> list[Case]:
    """Fixed random rollouts, one per ``(T, n_envs, λ)`` of ``shapes``: normal rewards and values, episode
    starts with probability 0.25 (always at t = 0), last dones with probability 0.5, γ uniform in [0.8, 0.99]
    (float32 arrays, as SB3's buffer holds)."""
    rng = np.random.default_rng(seed)
    cases: list[Case] = []
    for T, n, lam in shapes:
        starts = (rng.random((T, n)) < 0.25).astype(np.float32)
        starts[0] = 1.0
        cases.append((rng.normal(size=(T, n)).astype(np.float32), rng.normal(size=(T, n)).astype(np.float32), starts,
                      rng.normal(size=n).astype(np.float32), (rng.random(n) < 0.5).astype(np.float32),
                      float(rng.uniform(0.8, 0.99)), float(lam)))
    return cases


def check_advantages(student_fn: Callable[..., Any], cases: Iterable[Case], *, pass_lambda: bool, hint: str,
                     not_answered: str, label: str, rtol: float = 1e-4, atol: float = 1e-5) -> str:
    """Compare ``student_fn``'s advantages with SB3's ``RolloutBuffer`` (:func:`navlab.agents.sb3.reference.sb3_gae`).

    ``student_fn(rewards, values, episode_starts, last_values, last_dones, gamma[, lam])`` (``lam`` only with
    ``pass_lambda``) returns (T, n_envs) advantages; it gets copies, so changing them in place changes nothing.
    A ``None`` result returns ``not_answered``. A wrong answer raises ``AssertionError`` naming the case, the
    first wrong (step, env), its direction and how many entries differ, plus ``hint``; never SB3's value.
    Returns ``"correct on N rollouts (label)"``.
    """
    from navlab.agents.sb3.reference import sb3_gae

    reject_kit_answer(student_fn, "your advantage function")
    cases = list(cases)
    for i, (r, v, st, lv, ld, g, lam) in enumerate(cases):
        args = (r.copy(), v.copy(), st.copy(), lv.copy(), ld.copy(), g) + ((lam,) if pass_lambda else ())
        got = student_fn(*args)
        if got is None:
            return not_answered
        want, _ = sb3_gae(r, v, st, lv, ld, g, lam)
        try:
            got = np.asarray(got, dtype=float)
        except (TypeError, ValueError) as err:
            raise AssertionError(f"case {i}: return an array of shape {want.shape}, got {type(got).__name__}") from err
        assert got.shape == want.shape, f"case {i}: expected shape {want.shape}, got {got.shape}"
        bad = np.argwhere(~np.isclose(got, want, rtol=rtol, atol=atol))
        if len(bad):
            t, e = bad[0]
            where = f"case {i} (T={r.shape[0]}, {r.shape[1]} envs, γ={g:.3f}" + (f", λ={lam:g}" if pass_lambda else "") + ")"
            off = "not finite" if not np.isfinite(got[t, e]) else ("too high" if got[t, e] > want[t, e] else "too low")
            # SB3's value is not printed: it would hand the answer to a student who pastes it back
            raise AssertionError(f"{where}: step {t}, env {e} is {off} ({len(bad)} of {want.size} entries differ). "
                                 f"Hints: {hint}")
    return f"correct on {len(cases)} rollouts ({label})"
