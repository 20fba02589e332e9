"""Checks shared by the envs' config dataclasses and ``step()`` methods.

Every check raises ``ValueError`` (or ``TypeError`` for a value of the wrong kind) whose message
names the field, e.g. ``USVParams.target_radius must be a finite number > 0, got -1.0``.
"""

from __future__ import annotations

import math
from numbers import Integral, Real
from typing import Any, Sequence

import numpy as np
from gymnasium import spaces


def _is_real(value: Any) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool)


def number(owner: str, name: str, value: Any, *, low: float | None = None, high: float | None = None,
           low_open: bool = False, high_open: bool = False, error: type[Exception] = ValueError) -> float:
    """``value`` as a float, checked finite and inside the (half-)open or closed interval given."""
    what = "a finite number"
    if low is not None:
        what += f" {'>' if low_open else '>='} {low:g}"
    if high is not None:
        what += f"{' and' if low is not None else ''} {'<' if high_open else '<='} {high:g}"
    if not _is_real(value):
        raise error(f"{owner}.{name} must be {what}, got {value!r} ({type(value).__name__})")
    v = float(value)
    bad = not math.isfinite(v)
    if low is not None:
        bad = bad or (v <= low if low_open else v < low)
    if high is not None:
        bad = bad or (v >= high if high_open else v > high)
    if bad:
        raise error(f"{owner}.{name} must be {what}, got {value!r}")
    return v


def integer(owner: str, name: str, value: Any, *, low: int | None = None, high: int | None = None,
            error: type[Exception] = ValueError) -> int:
    """``value`` as an int (an int or numpy integer, not a float or bool), inside [low, high]."""
    if not isinstance(value, Integral) or isinstance(value, bool):
        raise error(f"{owner}.{name} must be an integer, got {value!r} ({type(value).__name__})")
    v = int(value)
    if (low is not None and v < low) or (high is not None and v > high):
        rng = f">= {low}" if high is None else (f"<= {high}" if low is None else f"in {low}..{high}")
        raise error(f"{owner}.{name} must be an integer {rng}, got {value!r}")
    return v


def sequence(owner: str, name: str, value: Any, length: int) -> tuple:
    """``value`` as a tuple of exactly ``length`` items."""
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise ValueError(f"{owner}.{name} must be a sequence of {length} values, got {value!r}")
    out = tuple(value.tolist() if isinstance(value, np.ndarray) else value)
    if len(out) != length:
        raise ValueError(f"{owner}.{name} must have exactly {length} values, got {len(out)}: {value!r}")
    return out


def numbers(owner: str, name: str, value: Any, length: int, **bounds: Any) -> tuple[float, ...]:
    """A tuple of ``length`` finite floats, each inside the bounds of :func:`number`."""
    items = sequence(owner, name, value, length)
    return tuple(number(owner, f"{name}[{i}]", v, **bounds) for i, v in enumerate(items))


def choice(owner: str, name: str, value: Any, choices: Sequence[Any]) -> Any:
    """``value`` if it is one of ``choices``."""
    if value not in tuple(choices):
        raise ValueError(f"{owner}.{name} must be one of {', '.join(map(repr, choices))}; got {value!r}")
    return value


def flag(owner: str, name: str, value: Any) -> bool:
    """A bool (or numpy bool)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{owner}.{name} must be True or False, got {value!r}")
    return bool(value)


def set_field(obj: Any, name: str, value: Any) -> None:
    """Assign a field of a frozen dataclass inside ``__post_init__`` (normalised values)."""
    object.__setattr__(obj, name, value)


# ----------------------------------------------------------------------------- actions
def discrete_action(space: spaces.Discrete, action: Any, meaning: str = "") -> int:
    """The int of a valid ``Discrete`` action, else a ``ValueError`` saying what was wrong.

    Accepted: a Python or numpy integer, or a 0-d integer array (what SB3's ``predict`` returns
    for one observation). Rejected: floats (even integral ones), NaN, bools, arrays of any other
    shape, values outside ``start .. start + n - 1``.
    """
    n, start = int(space.n), int(space.start)
    if type(action) is int and start <= action < start + n:  # the common case, checked first (hot loop)
        return action
    valid = f"an integer in {start}..{start + n - 1}" + (f" ({meaning})" if meaning else "")
    a = action
    if isinstance(a, np.ndarray):
        if a.shape != ():
            raise ValueError(f"action must be {valid}, got an array of shape {a.shape}")
        a = a[()]
    if isinstance(a, (bool, np.bool_)) or not isinstance(a, Integral):
        raise ValueError(f"action must be {valid}, got {action!r} ({type(action).__name__})")
    if not start <= int(a) < start + n:
        raise ValueError(f"action must be {valid}, got {int(a)}")
    return int(a)


def box_action(space: spaces.Box, action: Any, rtol: float = 1e-6) -> np.ndarray:
    """A valid ``Box`` action as a float64 array of the space's shape, clipped to the bounds.

    Raises ``ValueError`` for a wrong shape, a non-numeric value, NaN or infinity, or a value
    outside ``[low, high]`` by more than ``rtol`` (relative to the bound; float32 rounding of a
    bound itself is accepted).
    """
    try:
        a = np.asarray(action, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"action must be a numeric array of shape {space.shape}, got {action!r}") from None
    if a.shape != space.shape:
        raise ValueError(f"action must have shape {space.shape}, got shape {a.shape}: {action!r}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action must be finite (no NaN or infinity), got {a.tolist()}")
    low, high = space.low.astype(float), space.high.astype(float)
    tol = rtol * np.maximum(1.0, np.maximum(np.abs(low), np.abs(high)))
    if np.any(a < low - tol) or np.any(a > high + tol):
        raise ValueError(f"action {a.tolist()} is outside the action space [{low.tolist()}, {high.tolist()}]")
    return np.clip(a, low, high)
