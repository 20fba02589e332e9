"""Reward of the collision-avoidance scenarios, Eqs. 9-12 of the study.

    R_CA    = R_TC + R_OA + R_T                                          (Eq. 9)
    R_TC    = gamma_TC * exp(delta * ((cos(chi_T) + 1) / 2 - 1))         (Eq. 10)
              * min(1, U / tc_full_speed)                                (ours: chi_T at rest)
    R_OA    = -gamma_OA * sum_i exp(-(d_i / beta) ** 4)                  (Eq. 11)
    R_T     = +gamma_TE (target reached) | -gamma_TF (collision / left area) | 0   (Eq. 12)

:func:`reward_terms` is the public, vectorised form used by the env, the widgets, the
exercises and the tests.

chi_T at rest (our decision; the paper is silent). Eq. 10 rewards the *velocity* vector pointing
at the target, and a vessel at rest has none: the env used to fall back to the heading below
0.05 m/s, so a WAM-V sitting still with its bow on the target earned the full course reward
(gamma_TC per step, ~100 gamma_TC over an episode) without moving. The course term is now
multiplied by ``min(1, U / tc_full_speed)`` with U the speed over ground (m/s): zero at rest,
growing linearly, Eq. 10 unchanged from ``tc_full_speed`` (0.2 m/s, a tenth of the WAM-V's ~2 m/s
top speed and below the slowest mean speed the paper reports, 0.68 m/s) up. A linear ramp rather
than a hard cut-off keeps the reward continuous in the speed. ``tc_full_speed=0`` restores the old
behaviour (no scaling).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import NamedTuple

import numpy as np

#: Table 1 of the study: C_i_j uses GAMMA_OA[i-1] and GAMMA_TC[j-1].
GAMMA_OA_GRID: tuple[float, ...] = (0.1, 1.0, 5.0)
GAMMA_TC_GRID: tuple[float, ...] = (0.025, 0.05, 0.1)

#: Episode outcomes that carry a terminal reward (Eq. 12).
OUTCOMES: tuple[str, ...] = ("target_reached", "collision", "step_limit", "exited_workspace")


class RewardConfigError(ValueError):
    """A reward weight outside its allowed range."""


@dataclass(frozen=True)
class RewardConfig:
    """Weights of Eqs. 10-12. Defaults are the study's constants (§3) with the C_2_2 weights.

    Attributes:
        gamma_oa: obstacle-avoidance weight gamma_CA,OA (>= 0; Table 1: 0.1, 1, 5).
        gamma_tc: target-course weight gamma_CA,TC (>= 0; Table 1: 0.025, 0.05, 0.1).
        delta: sharpness of the target-course reward, Eq. 10 (>= 0; study: 5).
        beta: range of the obstacle penalty in metres, Eq. 11 (> 0; study: 25 m).
        gamma_te: reward for reaching the target, Eq. 12 (>= 0; study: 20).
        gamma_tf: penalty for a collision or leaving the workspace, Eq. 12 (>= 0; study: 20).
        tc_full_speed: speed over ground (m/s, >= 0) from which the course reward of Eq. 10 is paid
            in full; below it R_TC scales with U / tc_full_speed, so it vanishes at rest (ours, see the
            module docstring; 0 = no scaling, the behaviour before).
    """

    gamma_oa: float = 1.0
    gamma_tc: float = 0.05
    delta: float = 5.0
    beta: float = 25.0
    gamma_te: float = 20.0
    gamma_tf: float = 20.0
    tc_full_speed: float = 0.2

    def __post_init__(self) -> None:
        for name in ("gamma_oa", "gamma_tc", "delta", "gamma_te", "gamma_tf", "beta", "tc_full_speed"):
            value = getattr(self, name)
            if not isinstance(value, (int, float, np.integer, np.floating)) or not np.isfinite(value):
                raise RewardConfigError(f"reward weight {name} must be a finite number, got {value!r}")
        for name in ("gamma_oa", "gamma_tc", "delta", "gamma_te", "gamma_tf", "tc_full_speed"):
            if getattr(self, name) < 0:
                raise RewardConfigError(
                    f"reward weight {name} must be >= 0, got {getattr(self, name)!r}"
                )
        if self.beta <= 0:
            raise RewardConfigError(f"beta (penalty range in metres, Eq. 11) must be > 0, got {self.beta!r}")

    @classmethod
    def from_name(cls, name: str) -> "RewardConfig":
        """The weights of the study's agent ``"C_i_j"`` (Table 1), e.g. ``"C_3_1"``.

        Exactly ``C_i_j`` with i, j in 1..3; anything else (``"C_1_1_junk"``, ``"C_2_1_D2"``: strip
        a training-variant suffix first) raises :class:`RewardConfigError`.
        """
        parts = str(name).split("_") if isinstance(name, str) else []
        if len(parts) != 3 or parts[0] != "C" or not parts[1].isdigit() or not parts[2].isdigit():
            raise RewardConfigError(f"agent name must be exactly 'C_i_j' with i, j in 1..3 (Table 1), "
                                    f"got {name!r}; valid names: {', '.join(grid_names())}")
        i, j = int(parts[1]), int(parts[2])
        if not (1 <= i <= 3 and 1 <= j <= 3):
            raise RewardConfigError(f"agent name {name!r}: i and j of 'C_i_j' must be in 1..3 (Table 1); "
                                    f"valid names: {', '.join(grid_names())}")
        return cls(gamma_oa=GAMMA_OA_GRID[i - 1], gamma_tc=GAMMA_TC_GRID[j - 1])

    def as_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in asdict(self).items()}


def grid_names() -> list[str]:
    """The nine agent names of Table 1 in the paper's table order (C_1_1, C_2_1, C_3_1, C_1_2, ...)."""
    return [f"C_{i}_{j}" for j in (1, 2, 3) for i in (1, 2, 3)]


class RewardTerms(NamedTuple):
    """The three terms of Eq. 9 (arrays broadcast like the inputs)."""

    target_course: np.ndarray | float
    obstacle_avoidance: np.ndarray | float
    terminal: float

    @property
    def total(self) -> np.ndarray | float:
        return self.target_course + self.obstacle_avoidance + self.terminal


def reward_terms(
    chi_t: float | np.ndarray,
    obstacle_distances: float | np.ndarray,
    config: RewardConfig,
    outcome: str | None = None,
    *,
    speed: float | np.ndarray | None = None,
) -> RewardTerms:
    """The target-course, obstacle-avoidance and terminal rewards of Eqs. 10-12.

    Args:
        chi_t: heading error chi_T in radians, the angle between the WAM-V's velocity vector
            and the vector to the target; a scalar or an array of any shape ``S``.
        obstacle_distances: distances to the obstacles in metres; shape ``(n,)`` for one
            state, or ``S + (n,)`` for many (the last axis is summed, Eq. 11). ``n`` may be 0.
        config: the weights (:class:`RewardConfig`).
        outcome: ``None`` while the episode runs, else one of ``OUTCOMES``; it sets the terminal
            term of Eq. 12 (``step_limit`` gives 0).
        speed: the WAM-V's speed over ground U in m/s (scalar or broadcasting with ``chi_t``); the
            course term is multiplied by ``min(1, U / config.tc_full_speed)``. ``None`` (default):
            no scaling, Eq. 10 as written, i.e. the vessel is taken to be moving; the env always
            passes its speed.

    Returns:
        :class:`RewardTerms` ``(target_course, obstacle_avoidance, terminal)``; the first two
        have shape ``S``.
    """
    if not isinstance(config, RewardConfig):
        raise TypeError(f"config must be a RewardConfig, got {type(config).__name__}")
    chi = np.asarray(chi_t, dtype=float)
    dist = np.asarray(obstacle_distances, dtype=float)
    if dist.ndim == 0:
        dist = dist[None]
    if np.any(dist < 0) or np.any(~np.isfinite(dist) & ~np.isposinf(dist)):
        raise ValueError("obstacle_distances must be non-negative metres (inf allowed for absent obstacles)")
    r_tc = config.gamma_tc * np.exp(config.delta * ((np.cos(chi) + 1.0) / 2.0 - 1.0))  # Eq. 10
    if speed is not None and config.tc_full_speed > 0:  # chi_T at rest: fade R_TC out below tc_full_speed
        u = np.asarray(speed, dtype=float)
        if np.any(~np.isfinite(u)) or np.any(u < 0):
            raise ValueError(f"speed must be finite and >= 0 (m/s), got {speed!r}")
        r_tc = r_tc * np.minimum(1.0, u / config.tc_full_speed)
    r_oa = -config.gamma_oa * np.sum(np.exp(-((dist / config.beta) ** 4)), axis=-1)  # Eq. 11
    if outcome is None or outcome == "step_limit":
        r_t = 0.0
    elif outcome == "target_reached":
        r_t = float(config.gamma_te)
    elif outcome in ("collision", "exited_workspace"):
        r_t = -float(config.gamma_tf)
    else:
        raise ValueError(f"outcome must be None or one of {OUTCOMES}, got {outcome!r}")  # Eq. 12
    if r_tc.ndim == 0:
        r_tc = float(r_tc)
    if np.ndim(r_oa) == 0:
        r_oa = float(r_oa)
    return RewardTerms(r_tc, r_oa, r_t)
