"""``ConnectivityCity``: a UAV crossing a 500 m × 500 m city while keeping its cellular link.

The scene of the connectivity thesis (``shared/papers/004``, Table 5.1): the UAV flies at 100 m and
30 m/s over a 500 m × 500 m area with 3 buildings (80–110 m tall) and 3 base stations (BSs, 20 m);
it starts at [0, 0], [70, 0] or [200, 0] and must reach the end position "[x = 250 m, y = 500 m],
radius of 50 m". The link quality is the SINR of :mod:`navlab.envs.radio` (Eqs. 1–5).

Two action modes, one per algorithm of the thesis:

* ``"discrete"`` (DQN): the 8 directions of Table 4.1, ``Discrete(8)``, each a 30 m move;
* ``"continuous"`` (A2C): ``a = [x, y] ∈ [−1, 1]²`` (Section 3.3.2), ``Box(-1, 1, (2,))``.

The reproduction defaults follow the thesis's text (issue 12); the variants of the first release are
options of :class:`CityConfig` (``CityConfig.release1()`` gives all of them at once).

* **Step length.** The UAV flies at 30 m/s and the env decides once per second: a DQN action moves
  ``step_length = 30`` m along its Table 4.1 heading (the diagonals (1, 1) normalised, so all 8 have
  the same reach: the action's meaning, a direction, is the paper's). A continuous action is, by
  default, the thesis's *displacement*: ``a = [x, y]`` moves ``step_length · a`` metres, its length
  capped at ``step_length`` (``continuous_action="displacement"``: the UAV never exceeds 30 m/s, and
  A2C sets its own step length, e.g. a short last step into the goal). ``continuous_action="heading"``
  (release 1) flies the heading ``atan2(y, x)`` a full 30 m (``a = 0`` gives east).
* **Distance term of Eq. 6, and its sign.** Eq. 6 rewards ω1·d_t with d "the distance to the
  destination" and says the reward uses "the difference between the next action and the current
  action". We use the *progress* of this step, ``(d_before − d_after) / step_length`` ∈ [−1, 1]:
  positive when the UAV gets closer (so ω1 > 0 pulls toward the goal). Distances are to the
  goal centre [250, 500].
* **SINR term and its normalisation.** ``s = clip((SINR_dB − sinr_lo_db) / (sinr_hi_db − sinr_lo_db), 0, 1)``
  with the range [0, 35] dB: the span of the thesis's SINR convention (θ in degrees inside η; the
  best single-BS line-of-sight SINR is 32.5 dB, see :func:`navlab.envs.radio.los_ceiling_db`).
  Release 1 used [0, 70] dB (the radians convention's span).
* **SINR term's offset** (``sinr_reward``). Eq. 6 as printed adds ``+ω2·s`` per step
  (``"literal"``). With γ = 0.9 that pays an agent more for circling in good signal than for entering
  the goal, which ends the episode and its income (:func:`loiter_vs_enter` computes both returns;
  a test pins it). The default is ``"shifted"``, ``ω2·(s − 1)`` ≤ 0: Eq. 6 minus the constant ω2
  per step, so the trade-off between distance and signal is the thesis's but arriving is never a
  loss. This is a deviation from the letter of Eq. 6, documented in ``docs/ch03.md``.
* **Collisions.** Buildings taller than the UAV altitude block it. A move whose segment crosses
  such a footprint gives reward −1 (Eq. 6, B(t) = 1) and the UAV stays where it is; lower buildings
  are flown over (but still block radio links).
* **Episode end.** Terminated on reaching the goal region, or on leaving the area (the thesis's
  ``_computeDone``), without a penalty (``out_of_area_penalty = 0``; the step's reward is Eq. 6 at
  the point reached; release 1 added −10); truncated after ``max_steps = 60`` steps. Without the
  penalty and with the shifted SINR term, leaving is a way out of the SINR costs when ω2 is large:
  at ω = (0.2, 0.8) our A2C learned to fly off the map in its first step (``docs/ch03.md``). Reading
  the thesis's early end ("to accelerate the training") as a *truncation* would remove that, but
  Gymnasium's ``check_env`` refuses an env that can truncate on its first step, and every start
  lies on the area's edge.
* **Goal region** (``goal_shape``). "Within a 50 m range of [250, 500]" read as the box
  |x − 250| ≤ 50, |y − 500| ≤ 50 (``"box"``, default): it admits all six of the thesis's flight
  distances, whereas the 50 m disc (``"disc"``, release 1) cannot: the thesis's DQN from [70, 0] flew
  472.2 m, less than the 481.4 m from [70, 0] to the nearest point of the disc.
* **Starts.** One of Table 5.1's three, drawn at each reset with ``start="random"``; with
  ``start_jitter_m > 0`` the start's x is drawn uniformly from [x − j, x + j] ∩ [0, W] instead, for
  training; any point of the area can be given as a start (validation starts).
* **State.** Box [0, 1]^20: UAV x/W, y/H; goal x/W, y/H; the 3 buildings as x0/W, x1/W, y0/H,
  y1/H, height/(1.5·UAV altitude) (a fixed-size summary: always 3 slots, unused slots zero); and the
  current normalised SINR s. The altitude is constant and therefore left out.
* **ω range.** ω1 ∈ (0, 1] (the goal must attract), ω2 ∈ [0, 1]; default ω1 = ω2 = 0.5.

Speed: a step evaluates the SINR at one point with the per-point path of :mod:`navlab.envs.radio`
(plain Python floats) and builds the observation without numpy calls in the loop
(``benchmarks/bench_ch03.py`` prints its steps/s beside CartPole's).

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
from navlab.envs.radio import BaseStation, Building, Scene, heatmap, prepare

START_POINTS: tuple[tuple[float, float], ...] = ((0.0, 0.0), (70.0, 0.0), (200.0, 0.0))  # Table 5.1
GOAL: tuple[float, float] = (250.0, 500.0)  # Table 5.1
GOAL_RADIUS = 50.0  # Table 5.1 ("Radius of 50m"): the half-size of the goal box, or the disc's radius

# Table 4.1: action number -> (x, y) direction
ACTIONS_TABLE_4_1: tuple[tuple[int, int], ...] = (
    (1, 1), (0, 1), (-1, 1), (-1, 0), (1, 0), (-1, -1), (0, -1), (1, -1),
)
MAX_BUILDINGS = 3


# what the current city and release 1's share: the three BSs and the 80 m block on the routes
_BASE_STATIONS = (BaseStation(60.0, 330.0), BaseStation(420.0, 110.0), BaseStation(330.0, 440.0))
_CENTRE_BLOCK = Building(x=200.0, y=360.0, width=80.0, depth=50.0, height=80.0)


def default_scene() -> Scene:
    """The scene of Table 5.1 (the reproduction default since issue 12).

    The thesis gives counts and heights but not places (Fig. 5.1 is an image), so the places are
    our choice. The two buildings taller than the UAV (110 m and 105 m) stand *beside* the direct
    routes from the three starts to the goal (the thesis's flights are only 2–8 % longer than
    straight lines to the goal region, so nothing tall can stand across them): the 110 m tower
    north-west at (60, 420) (x 25–95 m), west of the leftmost direct route (x = 0.4·y, at least 156 m
    at the tower's heights), and the 105 m tower east at (420, 240) (x 390–450 m), east of the
    rightmost one (x = 200 + 0.22·y, at most 263 m at its heights). The 80 m block at (200, 360) stays on the routes: it is flown over but shadows
    links. The three BSs are unchanged. :func:`release1_scene` is the first release's city, with the
    two towers across the routes."""
    return Scene(
        buildings=(
            Building(x=60.0, y=420.0, width=70.0, depth=60.0, height=110.0),
            Building(x=420.0, y=240.0, width=60.0, depth=90.0, height=105.0),
            _CENTRE_BLOCK,
        ),
        base_stations=_BASE_STATIONS,
    )


def release1_scene(radio=None) -> Scene:
    """The first release's city: the 110 m and 105 m towers at (110, 200) and (330, 250), across the
    direct routes from [0, 0] and [70, 0]; same BSs. ``radio``: its :class:`RadioParams` (default
    the current defaults; release 1 also had θ in radians: ``RadioParams(gain_theta_unit="rad")``)."""
    from navlab.envs.radio import RadioParams

    return Scene(
        buildings=(
            Building(x=110.0, y=200.0, width=70.0, depth=60.0, height=110.0),
            Building(x=330.0, y=250.0, width=60.0, depth=90.0, height=105.0),
            _CENTRE_BLOCK,
        ),
        base_stations=_BASE_STATIONS,
        radio=radio if radio is not None else RadioParams(),
    )


def _direction_table() -> np.ndarray:
    d = np.asarray(ACTIONS_TABLE_4_1, dtype=float)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


@dataclass(frozen=True)
class CityConfig:
    """Env parameters beyond the scene (recorded with pretrained agents). See the module doc.

    omega1, omega2: the weights of Eq. 6 (ω1 ∈ (0, 1], ω2 ∈ [0, 1]).
    step_length: m per step (30 m/s × 1 s; the most a continuous displacement may move).
    max_steps: step limit.
    sinr_lo_db, sinr_hi_db: the range mapped to [0, 1] for state and reward ([0, 35] dB; release 1: 70).
    sinr_reward: ``"shifted"`` ω2·(s − 1) (default) or ``"literal"`` ω2·s (Eq. 6 as printed).
    collision_penalty: Eq. 6's −1.
    out_of_area_penalty: added on the step that leaves the area (0; release 1: −10).
    goal_shape: ``"box"`` (±``GOAL_RADIUS`` around the goal, default) or ``"disc"`` (release 1).
    continuous_action: ``"displacement"`` (default) or ``"heading"`` (release 1); continuous mode only.
    start_jitter_m: uniform ± offset of the start's x at each reset (0: Table 5.1's exact starts).
    """

    omega1: float = 0.5
    omega2: float = 0.5
    step_length: float = 30.0
    max_steps: int = 60
    sinr_lo_db: float = 0.0
    sinr_hi_db: float = 35.0
    sinr_reward: str = "shifted"
    collision_penalty: float = -1.0
    out_of_area_penalty: float = 0.0
    goal_shape: str = "box"
    continuous_action: str = "displacement"
    start_jitter_m: float = 0.0

    def __post_init__(self) -> None:
        if not (check._is_real(self.omega1) and 0.0 < self.omega1 <= 1.0):
            raise ValueError(f"omega1 (ω1, weight of the progress term) must be in (0, 1], got {self.omega1!r}")
        if not (check._is_real(self.omega2) and 0.0 <= self.omega2 <= 1.0):
            raise ValueError(f"omega2 (ω2, weight of the SINR term) must be in [0, 1], got {self.omega2!r}")
        check.set_field(self, "step_length",
                        check.number("CityConfig", "step_length", self.step_length, low=0.0, low_open=True))
        check.set_field(self, "max_steps", check.integer("CityConfig", "max_steps", self.max_steps, low=1))
        check.choice("CityConfig", "sinr_reward", self.sinr_reward, ("shifted", "literal"))
        check.choice("CityConfig", "goal_shape", self.goal_shape, ("box", "disc"))
        check.choice("CityConfig", "continuous_action", self.continuous_action, ("displacement", "heading"))
        for f in fields(self):
            if f.name not in ("max_steps", "sinr_reward", "goal_shape", "continuous_action"):  # plain floats
                check.set_field(self, f.name, check.number("CityConfig", f.name, getattr(self, f.name)))
        if self.start_jitter_m < 0:
            raise ValueError(f"CityConfig.start_jitter_m must be >= 0 m, got {self.start_jitter_m!r}")
        if not self.sinr_hi_db > self.sinr_lo_db:
            raise ValueError(f"CityConfig.sinr_hi_db ({self.sinr_hi_db!r}) must exceed sinr_lo_db ({self.sinr_lo_db!r})")

    @classmethod
    def release1(cls, **overrides: Any) -> "CityConfig":
        """The first release's variants (before issue 12): SINR range [0, 70] dB, ω2·(s − 1), −10 on
        leaving the area, the 50 m goal disc, continuous actions as headings of a full 30 m step."""
        kw = dict(sinr_hi_db=70.0, sinr_reward="shifted", out_of_area_penalty=-10.0, goal_shape="disc",
                  continuous_action="heading")
        kw.update(overrides)
        return cls(**kw)


def loiter_vs_enter(s: float, omega: Sequence[float] = (0.5, 0.5), gamma: float = 0.9,
                    sinr_reward: str = "literal") -> dict:
    """Discounted returns, next to the goal, of entering it now vs circling on (Eq. 6, our progress term).

    *Enter*: one step of full progress (+1), then the episode ends. *Circle*: step away and back for
    ever (progress −1, +1, −1, … — or, with the displacement action, hover in place), earning the
    SINR term ``s`` at every step. ``sinr_reward`` ``"literal"`` adds ω2·s, ``"shifted"`` ω2·(s − 1).

    Returns ``{"enter", "circle", "hover", "enter_is_best"}`` (γ-discounted sums).
    """
    w1, w2 = (float(w) for w in omega)
    if sinr_reward not in ("literal", "shifted"):
        raise ValueError(f"sinr_reward must be 'literal' or 'shifted', got {sinr_reward!r}")
    if not (0.0 <= s <= 1.0 and 0.0 < gamma < 1.0):
        raise ValueError(f"need s in [0, 1] and gamma in (0, 1), got s={s!r}, gamma={gamma!r}")
    term = w2 * s if sinr_reward == "literal" else w2 * (s - 1.0)
    enter = w1 * 1.0 + term
    circle = -w1 / (1.0 + gamma) + term / (1.0 - gamma)  # progress −1, +1, −1, ... plus the SINR term
    hover = term / (1.0 - gamma)  # a zero displacement: no progress, the SINR term for ever
    return {"enter": enter, "circle": circle, "hover": hover, "enter_is_best": enter > max(circle, hover)}


class ConnectivityCity(gym.Env):
    """Connectivity-aware UAV trajectory env (thesis Sections 3.3, 5.2).

    Args:
        action_mode: ``"discrete"`` (Table 4.1, for DQN) or ``"continuous"`` ([−1, 1]², for A2C).
        start: 0, 1, 2 (index into Table 5.1's starts), a point (x, y) of the area in m, or
            ``"random"`` (one of the three, drawn at each reset).
        omega: (ω1, ω2) of Eq. 6.
        scene: buildings and BSs (default :func:`default_scene`).
        config: other parameters (:class:`CityConfig`); ``omega`` overrides its weights.
        render_mode: ``None`` or ``"rgb_array"``.

    Spaces: ``action_space`` is ``Discrete(8)`` (Table 4.1) or ``Box(-1, 1, (2,), float32)``;
    ``observation_space`` is ``Box(0, 1, (20,), float32)``, see the module doc. Info: ``sinr_db``,
    ``serving``, ``position`` (m), ``distance_flown`` (m), ``collisions``, ``reached_goal``.
    Reward: Eq. 6 as the module doc explains. Episode end: terminated in the goal region or on
    leaving the area; truncated after ``config.max_steps`` steps. ``step()`` raises ``ValueError``
    for an action outside the action space (NaN, wrong shape, out of range, a float for ``Discrete``).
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
        self.start_index, self.start_point = self._parse_start(start)
        self.goal = np.asarray(GOAL, dtype=float)
        self._boxes = self.scene.boxes()
        self._blocking = self._boxes[self._boxes[:, 4] > self.scene.uav_height] if len(self._boxes) else self._boxes
        self._blocking_t = tuple(tuple(map(float, b[:4])) for b in self._blocking)
        self._dirs = _direction_table()
        self._dirs_t = tuple((float(dx), float(dy)) for dx, dy in self._dirs)
        self._prep = prepare(self.scene)
        if action_mode == "discrete":
            self.action_space = spaces.Discrete(8)
        else:
            self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = spaces.Box(0.0, 1.0, shape=(4 + 5 * MAX_BUILDINGS + 1,), dtype=np.float32)
        self._layout = self._layout_summary()
        w, h = self.scene.size
        self._obs_template = np.concatenate([[0.0, 0.0, min(GOAL[0] / w, 1.0), min(GOAL[1] / h, 1.0)],
                                             self._layout, [0.0]]).astype(np.float32)
        self._heat: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.pos = np.asarray(START_POINTS[0], dtype=float)
        self.path: list[np.ndarray] = []
        self.sinr_trace: list[float] = []
        self._steps = 0
        self._started = False

    # ----------------------------------------------------------------- set-up helpers
    def _parse_start(self, start: Any) -> tuple[int | None, tuple[float, float] | None]:
        """(index into START_POINTS or None, point or None); ``(None, None)`` means random."""
        valid = ("0, 1, 2, one of " + ", ".join(f"[{x:g}, {y:g}]" for x, y in START_POINTS)
                 + ", another (x, y) inside the area, or 'random'")
        if isinstance(start, str):
            if start == "random":
                return None, None
            raise ValueError(f"unknown start point {start!r}; valid starts: {valid}")
        if isinstance(start, (int, np.integer)) and not isinstance(start, bool):
            if 0 <= int(start) < len(START_POINTS):
                return int(start), START_POINTS[int(start)]
            raise ValueError(f"unknown start point {start!r}; valid starts: {valid}")
        try:
            xy = tuple(float(v) for v in start)
        except TypeError:
            raise ValueError(f"unknown start point {start!r}; valid starts: {valid}") from None
        if len(xy) != 2 or not all(math.isfinite(v) for v in xy):
            raise ValueError(f"unknown start point {start!r}; valid starts: {valid}")
        for i, p in enumerate(START_POINTS):
            if np.allclose(xy, p):
                return i, p
        w, h = self.scene.size
        if not (0.0 <= xy[0] <= w and 0.0 <= xy[1] <= h):
            raise ValueError(f"start point {start!r} is outside the {w:g} m × {h:g} m area; valid starts: {valid}")
        for x0, x1, y0, y1 in getattr(self, "_blocking_t", ()) or self._tall_footprints():
            if x0 < xy[0] < x1 and y0 < xy[1] < y1:
                raise ValueError(f"start point {start!r} lies inside a building taller than the UAV")
        return None, (xy[0], xy[1])

    def _tall_footprints(self) -> list[tuple[float, float, float, float]]:
        return [b.bounds for b in self.scene.buildings if b.height > self.scene.uav_height]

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

    def _s(self, sinr_db: float) -> float:
        c = self.config
        v = (sinr_db - c.sinr_lo_db) / (c.sinr_hi_db - c.sinr_lo_db)
        return 0.0 if v < 0.0 else (1.0 if v > 1.0 else v)

    def in_goal(self, x: float, y: float) -> bool:
        """Whether (x, y) m lies in the goal region (box or disc of :data:`GOAL_RADIUS`)."""
        gx, gy = GOAL
        if self.config.goal_shape == "box":
            return abs(x - gx) <= GOAL_RADIUS and abs(y - gy) <= GOAL_RADIUS
        return math.hypot(x - gx, y - gy) <= GOAL_RADIUS

    def _radio(self, x: float, y: float) -> tuple[float, int]:
        return self._prep.sinr_point(x, y, self.scene.uav_height)

    def _obs(self) -> np.ndarray:
        w, h = self.scene.size
        obs = self._obs_template.copy()
        ux, uy = self._x / w, self._y / h
        obs[0] = 0.0 if ux < 0.0 else (1.0 if ux > 1.0 else ux)
        obs[1] = 0.0 if uy < 0.0 else (1.0 if uy > 1.0 else uy)
        obs[-1] = self._s(self._sinr)
        return obs

    def _info(self) -> dict:
        return {
            "sinr_db": self._sinr, "serving": self._serving, "position": np.array((self._x, self._y)),
            "distance_flown": self._flown, "collisions": self._collisions,
            "reached_goal": self._reached,
        }

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        idx, point = self.start_index, self.start_point
        if options and "start" in options:
            idx, point = self._parse_start(options["start"])
        if point is None:
            idx = int(self.np_random.integers(len(START_POINTS)))
            point = START_POINTS[idx]
            j = self.config.start_jitter_m
            if j > 0:  # uniform on [x − j, x + j] ∩ [0, W]
                lo, hi = max(point[0] - j, 0.0), min(point[0] + j, self.scene.size[0])
                point = (float(self.np_random.uniform(lo, hi)), point[1])
        self.current_start = idx
        self._x, self._y = float(point[0]), float(point[1])
        self.pos = np.array((self._x, self._y))
        self._sinr, self._serving = self._radio(self._x, self._y)
        self._steps = 0
        self._flown = 0.0
        self._collisions = 0
        self._reached = False
        self.path = [self.pos]
        self.sinr_trace = [self._sinr]
        self._started = True
        return self._obs(), self._info()

    def displacement(self, action: Any) -> tuple[float, float]:
        """The move (dx, dy) in m that ``action`` asks for in the current action mode (validated)."""
        L = self.config.step_length
        if self.action_mode == "discrete":
            a = action
            if type(a) is not int:  # fast path for ints; everything else through the full check
                if isinstance(a, np.ndarray) and a.shape == () and a.dtype.kind in "iu":
                    a = int(a)
                elif isinstance(a, np.integer):
                    a = int(a)
                else:
                    a = check.discrete_action(self.action_space, action, "discrete action, Table 4.1 (0..7)")
            if not 0 <= a < 8:
                a = check.discrete_action(self.action_space, action, "discrete action, Table 4.1 (0..7)")
            dx, dy = self._dirs_t[a]
            return L * dx, L * dy
        if isinstance(action, np.ndarray) and action.shape == (2,) and action.dtype.kind == "f":
            ax, ay = float(action[0]), float(action[1])
            if not (-1.000001 <= ax <= 1.000001 and -1.000001 <= ay <= 1.000001):  # NaN fails too
                ax, ay = check.box_action(self.action_space, action).tolist()
        else:
            ax, ay = check.box_action(self.action_space, action).tolist()
        ax = -1.0 if ax < -1.0 else (1.0 if ax > 1.0 else ax)
        ay = -1.0 if ay < -1.0 else (1.0 if ay > 1.0 else ay)
        if self.config.continuous_action == "heading":
            ang = math.atan2(ay, ax)
            return L * math.cos(ang), L * math.sin(ang)
        norm = math.hypot(ax, ay)
        scale = L / norm if norm > 1.0 else L  # displacement: at most step_length metres
        return scale * ax, scale * ay

    def heading(self, action: Any) -> np.ndarray:
        """Unit direction (2,) of ``action``'s move (east for a zero displacement)."""
        dx, dy = self.displacement(action)
        n = math.hypot(dx, dy)
        return np.array((dx / n, dy / n)) if n > 0 else np.array((1.0, 0.0))

    def _collides(self, x0: float, y0: float, x1: float, y1: float) -> bool:
        """Whether the horizontal move (x0, y0) → (x1, y1) crosses a tall footprint's interior."""
        for bx0, bx1, by0, by1 in self._blocking_t:
            if (x0 <= bx0 and x1 <= bx0) or (x0 >= bx1 and x1 >= bx1) or (y0 <= by0 and y1 <= by0) \
                    or (y0 >= by1 and y1 >= by1):
                continue
            enter, leave = 0.0, 1.0
            hit = True
            for p, q, lo, hi in ((x0, x1, bx0, bx1), (y0, y1, by0, by1)):
                d = q - p
                if d == 0.0:
                    if not (lo < p < hi):
                        hit = False
                        break
                    continue
                t1 = (lo - p) / d
                t2 = (hi - p) / d
                if t1 > t2:
                    t1, t2 = t2, t1
                enter = max(enter, t1)
                leave = min(leave, t2)
            if hit and leave > enter:
                return True
        return False

    def step(self, action: Any):
        if not self._started:
            raise RuntimeError("call reset() before step(): the UAV has no start point yet")
        c = self.config
        mx, my = self.displacement(action)
        x0, y0 = self._x, self._y
        nx, ny = x0 + mx, y0 + my
        self._steps += 1
        terminated = False
        gx, gy = GOAL
        collided = bool(self._blocking_t) and self._collides(x0, y0, nx, ny)
        if collided:  # Eq. 6, B(t) = 1: penalty, the UAV stays
            self._collisions += 1
            reward = c.collision_penalty
        else:
            w, h = self.scene.size
            self._x, self._y = nx, ny
            self.pos = np.array((nx, ny))
            self._flown += math.hypot(mx, my)
            self._sinr, self._serving = self._radio(nx, ny)
            progress = (math.hypot(x0 - gx, y0 - gy) - math.hypot(nx - gx, ny - gy)) / c.step_length
            s = self._s(self._sinr)
            sinr_term = s if c.sinr_reward == "literal" else s - 1.0
            reward = c.omega1 * progress + c.omega2 * sinr_term  # Eq. 6
            if not (0.0 <= nx <= w and 0.0 <= ny <= h):  # left the area: the episode ends
                reward += c.out_of_area_penalty
                terminated = True
            elif self.in_goal(nx, ny):
                self._reached = True
                terminated = True
            self.path.append(self.pos)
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
