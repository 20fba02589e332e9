"""``ConnectivityCity``: a UAV crossing a 500 m × 500 m city while keeping its cellular link.

The scene of the connectivity thesis (``shared/papers/004``, Table 5.1): the UAV flies at 100 m and
30 m/s over a 500 m × 500 m area with 3 buildings (80–110 m tall) and 3 base stations (BSs, 20 m);
it starts at [0, 0], [70, 0] or [200, 0] and must reach the goal disc centred at [250, 500] with a
radius of 50 m. The link quality is the SINR of :mod:`navlab.envs.radio` (Eqs. 1–5).

Two action modes, one per algorithm of the thesis:

* ``"discrete"`` (DQN): the 8 directions of Table 4.1, ``Discrete(8)``;
* ``"continuous"`` (A2C): ``a = [x, y] ∈ [−1, 1]²`` (Section 3.3.2), ``Box(-1, 1, (2,))``.

Choices the thesis leaves open, and what this env does:

* **Step length.** The UAV flies at 30 m/s and the env decides once per second, so every step moves
  ``step_length = 30`` m along the chosen heading. Table 4.1's diagonals (1, 1) are normalised to
  unit length, so all 8 actions have the same reach; a continuous action gives the heading
  ``atan2(y, x)`` and the same 30 m ("same reach"; ``a = 0`` gives heading 0, east, as atan2(0, 0) = 0).
* **Distance term of Eq. 6, and its sign.** Eq. 6 rewards ω1·d_t with d "the distance to the
  destination" and says the reward uses "the difference between the next action and the current
  action". We use the *progress* of this step, ``(d_before − d_after) / step_length`` ∈ [−1, 1]:
  positive when the UAV gets closer (so ω1 > 0 pulls toward the goal).
* **SINR term and its normalisation.** ``s = clip((SINR_dB − sinr_lo_db) / (sinr_hi_db − sinr_lo_db), 0, 1)``
  with the range [0, 70] dB (our radio model's values at 100 m lie between about −15 and 68 dB).
  Eq. 6 adds ω2·s, a positive amount per step, which would pay the agent for flying longer; we add
  ω2·(s − 1) ≤ 0 instead (Eq. 6 shifted by the constant ω2 per step), so a step in full signal costs
  nothing and a step in a coverage hole costs up to ω2, and the shortest good-signal path is optimal.
* **Collisions.** Buildings taller than the UAV altitude block it. A move whose 30 m segment crosses
  such a footprint gives reward −1 (Eq. 6, B(t) = 1) and the UAV stays where it is; lower buildings
  are flown over (but still block radio links).
* **Episode end.** Terminated on reaching the goal disc, or on leaving the area (reward
  ``out_of_area_penalty = −10``, our choice: without it, ending the episode early would be a way
  out of the SINR costs); truncated after ``max_steps = 60`` steps (1 800 m).
* **State.** Box [0, 1]^20: UAV x/W, y/H; goal x/W, y/H; the 3 buildings as x0/W, x1/W, y0/H,
  y1/H, height/(1.5·UAV altitude) (a fixed-size summary: always 3 slots, unused slots zero); and the
  current normalised SINR s. The altitude is constant and therefore left out.
* **ω range.** ω1 ∈ (0, 1] (the goal must attract), ω2 ∈ [0, 1]; default ω1 = ω2 = 0.5.

Registered as ``gymnasium.make("navlab/ConnectivityCity-v0")`` (discrete, for DQN) and
``"navlab/ConnectivityCityContinuous-v0"`` (continuous, for A2C); other arguments as keywords.
``step()`` before ``reset()`` raises ``RuntimeError``; ``render()`` before ``reset()`` draws the
scene without a path.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from navlab.envs import _validate as check
from navlab.envs.radio import BaseStation, Building, Scene, heatmap, radio_map, segment_hits_boxes

START_POINTS: tuple[tuple[float, float], ...] = ((0.0, 0.0), (70.0, 0.0), (200.0, 0.0))  # Table 5.1
GOAL: tuple[float, float] = (250.0, 500.0)  # Table 5.1
GOAL_RADIUS = 50.0  # Table 5.1

# Table 4.1: action number -> (x, y) direction
ACTIONS_TABLE_4_1: tuple[tuple[int, int], ...] = (
    (1, 1), (0, 1), (-1, 1), (-1, 0), (1, 0), (-1, -1), (0, -1), (1, -1),
)
MAX_BUILDINGS = 3


def default_scene() -> Scene:
    """The scene of Table 5.1. The thesis gives counts and heights but not places (Fig. 5.1 is an
    image), so the places are our choice: two buildings taller than the UAV (110 m and 105 m) stand
    across the straight lines from the starts to the goal, one 80 m block is flown over but shadows
    the links, and the three BSs stand off the direct routes."""
    return Scene(
        buildings=(
            Building(x=110.0, y=200.0, width=70.0, depth=60.0, height=110.0),
            Building(x=330.0, y=250.0, width=60.0, depth=90.0, height=105.0),
            Building(x=200.0, y=360.0, width=80.0, depth=50.0, height=80.0),
        ),
        base_stations=(BaseStation(60.0, 330.0), BaseStation(420.0, 110.0), BaseStation(330.0, 440.0)),
    )


def _direction_table() -> np.ndarray:
    d = np.asarray(ACTIONS_TABLE_4_1, dtype=float)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


@dataclass(frozen=True)
class CityConfig:
    """Env parameters beyond the scene (recorded with pretrained agents).

    omega1, omega2: the weights of Eq. 6 (ω1 ∈ (0, 1], ω2 ∈ [0, 1]).
    step_length: m per step (30 m/s × 1 s). max_steps: step limit.
    sinr_lo_db, sinr_hi_db: the range mapped to [0, 1] for state and reward.
    collision_penalty: Eq. 6's −1. out_of_area_penalty: our choice, see the module doc.
    """

    omega1: float = 0.5
    omega2: float = 0.5
    step_length: float = 30.0
    max_steps: int = 60
    sinr_lo_db: float = 0.0
    sinr_hi_db: float = 70.0
    collision_penalty: float = -1.0
    out_of_area_penalty: float = -10.0

    def __post_init__(self) -> None:
        if not (check._is_real(self.omega1) and 0.0 < self.omega1 <= 1.0):
            raise ValueError(f"omega1 (ω1, weight of the progress term) must be in (0, 1], got {self.omega1!r}")
        if not (check._is_real(self.omega2) and 0.0 <= self.omega2 <= 1.0):
            raise ValueError(f"omega2 (ω2, weight of the SINR term) must be in [0, 1], got {self.omega2!r}")
        check.set_field(self, "step_length",
                        check.number("CityConfig", "step_length", self.step_length, low=0.0, low_open=True))
        check.set_field(self, "max_steps", check.integer("CityConfig", "max_steps", self.max_steps, low=1))
        for f in fields(self):
            if f.name != "max_steps":  # plain floats in the record
                check.set_field(self, f.name, check.number("CityConfig", f.name, getattr(self, f.name)))
        if not self.sinr_hi_db > self.sinr_lo_db:
            raise ValueError(f"CityConfig.sinr_hi_db ({self.sinr_hi_db!r}) must exceed sinr_lo_db ({self.sinr_lo_db!r})")


class ConnectivityCity(gym.Env):
    """Connectivity-aware UAV trajectory env (thesis Sections 3.3, 5.2).

    Args:
        action_mode: ``"discrete"`` (Table 4.1, for DQN) or ``"continuous"`` ([−1, 1]², for A2C).
        start: 0, 1, 2 (index into Table 5.1's starts), one of those points as (x, y), or
            ``"random"`` (one of the three, drawn at each reset).
        omega: (ω1, ω2) of Eq. 6.
        scene: buildings and BSs (default :func:`default_scene`).
        config: other parameters (:class:`CityConfig`); ``omega`` overrides its weights.
        render_mode: ``None`` or ``"rgb_array"``.

    Spaces: ``action_space`` is ``Discrete(8)`` (Table 4.1) or ``Box(-1, 1, (2,), float32)``;
    ``observation_space`` is ``Box(0, 1, (20,), float32)``, see the module doc. Info: ``sinr_db``,
    ``serving``, ``position`` (m), ``distance_flown`` (m), ``collisions``, ``reached_goal``.
    Reward: Eq. 6 as the module doc explains. Episode end: terminated at the goal disc or on leaving
    the area; truncated after ``config.max_steps`` steps. ``step()`` raises ``ValueError`` for an
    action outside the action space (NaN, wrong shape, out of range, a float for ``Discrete``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(
        self,
        action_mode: str = "discrete",
        start: int | str | Sequence[float] = "random",
        omega: Sequence[float] | None = None,
        scene: Scene | None = None,
        config: CityConfig | None = None,
        render_mode: str | None = None,
    ) -> None:
        if action_mode not in ("discrete", "continuous"):
            raise ValueError(f"action_mode must be 'discrete' or 'continuous', got {action_mode!r}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.action_mode = action_mode
        self.render_mode = render_mode
        if scene is not None and not isinstance(scene, Scene):
            raise TypeError(f"scene must be a navlab.envs.radio.Scene, got {type(scene).__name__}")
        if config is not None and not isinstance(config, CityConfig):
            raise TypeError(f"config must be a CityConfig, got {type(config).__name__}")
        self.scene = scene if scene is not None else default_scene()
        if len(self.scene.buildings) > MAX_BUILDINGS:
            raise ValueError(f"the state has room for {MAX_BUILDINGS} buildings, the scene has "
                             f"{len(self.scene.buildings)}")
        cfg = config or CityConfig()
        if omega is not None:
            w1, w2 = check.sequence("ConnectivityCity", "omega (the pair ω1, ω2)", omega, 2)
            cfg = replace(cfg, omega1=w1, omega2=w2)  # CityConfig checks each weight
        self.config = cfg
        self.start_index = self._parse_start(start)
        self.goal = np.asarray(GOAL, dtype=float)
        self._boxes = self.scene.boxes()
        self._blocking = self._boxes[self._boxes[:, 4] > self.scene.uav_height] if len(self._boxes) else self._boxes
        self._dirs = _direction_table()
        if action_mode == "discrete":
            self.action_space = spaces.Discrete(8)
        else:
            self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = spaces.Box(0.0, 1.0, shape=(4 + 5 * MAX_BUILDINGS + 1,), dtype=np.float32)
        self._layout = self._layout_summary()
        self._heat: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.pos = np.asarray(START_POINTS[0], dtype=float)
        self.path: list[np.ndarray] = []
        self.sinr_trace: list[float] = []
        self._steps = 0
        self._started = False

    # ----------------------------------------------------------------- set-up helpers
    @staticmethod
    def _parse_start(start: Any) -> int | None:
        valid = "0, 1, 2, one of " + ", ".join(f"[{x:g}, {y:g}]" for x, y in START_POINTS) + " or 'random'"
        if isinstance(start, str):
            if start == "random":
                return None
            raise ValueError(f"unknown start point {start!r}; valid starts: {valid}")
        if isinstance(start, (int, np.integer)) and not isinstance(start, bool):
            if 0 <= int(start) < len(START_POINTS):
                return int(start)
            raise ValueError(f"unknown start point {start!r}; valid starts: {valid}")
        try:
            xy = tuple(float(v) for v in start)
        except TypeError:
            raise ValueError(f"unknown start point {start!r}; valid starts: {valid}") from None
        for i, p in enumerate(START_POINTS):
            if len(xy) == 2 and np.allclose(xy, p):
                return i
        raise ValueError(f"unknown start point {start!r}; valid starts: {valid}")

    def _layout_summary(self) -> np.ndarray:
        w, h = self.scene.size
        out = np.zeros(5 * MAX_BUILDINGS)
        for i, (x0, x1, y0, y1, bh) in enumerate(self._boxes):
            out[5 * i:5 * i + 5] = (x0 / w, x1 / w, y0 / h, y1 / h, min(bh / (1.5 * self.scene.uav_height), 1.0))
        return out

    def params(self) -> dict:
        """The parameters that define the task (JSON-able; recorded with pretrained agents).

        ``config`` holds every field of :class:`CityConfig` and ``scene`` every field of the
        :class:`~navlab.envs.radio.Scene` (:meth:`Scene.to_params`), so a new field is recorded.
        """
        return {
            "env": "ConnectivityCity",
            "action_mode": self.action_mode,
            "scene": self.scene.to_params(),
            "config": asdict(self.config),
            "starts": [list(p) for p in START_POINTS],
            "goal": list(GOAL),
            "goal_radius": GOAL_RADIUS,
        }

    # ----------------------------------------------------------------- dynamics
    def normalised_sinr(self, sinr_db: np.ndarray | float) -> np.ndarray | float:
        """``clip((SINR_dB − lo) / (hi − lo), 0, 1)``."""
        c = self.config
        return np.clip((np.asarray(sinr_db) - c.sinr_lo_db) / (c.sinr_hi_db - c.sinr_lo_db), 0.0, 1.0)

    def _radio(self, xy: np.ndarray) -> tuple[float, int]:
        res = radio_map(np.array([[xy[0], xy[1], self.scene.uav_height]]), self.scene)
        return float(res.sinr_db[0]), int(res.serving[0])

    def _obs(self) -> np.ndarray:
        w, h = self.scene.size
        head = [self.pos[0] / w, self.pos[1] / h, self.goal[0] / w, self.goal[1] / h]
        obs = np.concatenate([head, self._layout, [self.normalised_sinr(self._sinr)]])
        return np.clip(obs, 0.0, 1.0).astype(np.float32)

    def _info(self) -> dict:
        return {
            "sinr_db": self._sinr, "serving": self._serving, "position": self.pos.copy(),
            "distance_flown": self._flown, "collisions": self._collisions,
            "reached_goal": self._reached,
        }

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        idx = self.start_index
        if options and "start" in options:
            idx = self._parse_start(options["start"])
        if idx is None:
            idx = int(self.np_random.integers(len(START_POINTS)))
        self.current_start = idx
        self.pos = np.asarray(START_POINTS[idx], dtype=float)
        self._sinr, self._serving = self._radio(self.pos)
        self._steps = 0
        self._flown = 0.0
        self._collisions = 0
        self._reached = False
        self.path = [self.pos.copy()]
        self.sinr_trace = [self._sinr]
        self._started = True
        return self._obs(), self._info()

    def heading(self, action: Any) -> np.ndarray:
        """Unit direction (2,) of ``action`` in the current action mode."""
        if self.action_mode == "discrete":
            a = check.discrete_action(self.action_space, action, "discrete action, Table 4.1 (0..7)")
            return self._dirs[a]
        a = check.box_action(self.action_space, action)  # continuous action [x, y] in [-1, 1]^2
        ang = math.atan2(a[1], a[0])
        return np.array([math.cos(ang), math.sin(ang)])

    def step(self, action: Any):
        if not self._started:
            raise RuntimeError("call reset() before step(): the UAV has no start point yet")
        c = self.config
        move = c.step_length * self.heading(action)
        new = self.pos + move
        self._steps += 1
        terminated = False
        d_before = float(np.linalg.norm(self.pos - self.goal))
        collided = False
        if len(self._blocking):
            p = np.array([self.pos[0], self.pos[1], 1.0])
            q = np.array([new[0], new[1], 1.0])
            collided = bool(segment_hits_boxes(p, q, self._blocking).any())
        w, h = self.scene.size
        if collided:  # Eq. 6, B(t) = 1: penalty, the UAV stays
            self._collisions += 1
            reward = c.collision_penalty
        elif not (0.0 <= new[0] <= w and 0.0 <= new[1] <= h):
            self.pos = new
            self._flown += c.step_length
            reward = c.out_of_area_penalty
            terminated = True
        else:
            self.pos = new
            self._flown += c.step_length
            self._sinr, self._serving = self._radio(self.pos)
            d_after = float(np.linalg.norm(self.pos - self.goal))
            progress = (d_before - d_after) / c.step_length
            reward = c.omega1 * progress + c.omega2 * (float(self.normalised_sinr(self._sinr)) - 1.0)  # Eq. 6
            if d_after <= GOAL_RADIUS:
                self._reached = True
                terminated = True
        if not collided:
            self.path.append(self.pos.copy())
            self.sinr_trace.append(self._sinr)
        truncated = (not terminated) and self._steps >= c.max_steps
        return self._obs(), float(reward), terminated, truncated, self._info()

    # ----------------------------------------------------------------- rendering
    def heat(self, resolution: float = 2.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The SINR heat map at the UAV altitude (cached at 2 m)."""
        if resolution != 2.0:
            return heatmap(self.scene, resolution)
        if self._heat is None:
            self._heat = heatmap(self.scene, 2.0)
        return self._heat

    def render(self):
        """An ``(H, W, 3)`` uint8 frame: heat map, scene and the path so far (``None`` unless
        ``render_mode="rgb_array"``). Before ``reset()`` it shows the scene without a path."""
        if self.render_mode != "rgb_array":
            return None
        from navlab.envs.connectivity_city_draw import render_frame  # matplotlib only when drawing

        return render_frame(self)
