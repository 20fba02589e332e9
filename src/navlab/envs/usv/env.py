"""``USVEnv``: a WAM-V in 3 DOF on a pymunk sea, for the study's CA1-CA3 scenarios.

* Agent step ``dt_agent = 1 s`` (the study's step budget counts 300 steps per CA1 episode);
  the physics runs ``n_substeps = 5`` substeps of 0.2 s, applying damping, thrust and
  disturbance forces at each.
* Action (Eq. 2): by default (``allocation="qp"``) the agent commands a body-frame wrench
  ``[X, Y, N]`` in [-1, 1]^3, scaled by ``tau_max`` (400 N, 250 N, 400 N m) and allocated to the T1
  thrusters by Eq. 1 (Table A1's bounds, azimuth rate included), solved by the cheap
  :class:`~navlab.envs.usv.allocation.QPAllocator`; ``allocation="slsqp"`` gives the same action
  meaning with the paper's SLSQP solver (~10x slower env); ``allocation="direct"`` is the documented
  faster option in which the agent commands the three thrusters' forces directly
  ([-1, 1] -> [u_min, u_max], azimuths held at 0), which the paper mentions as the alternative.
* Observation (Eqs. 3-8): ``[d_T, psi_T]`` and, for each obstacle slot, ``[d_O, psi_O, v_O,
  chi_O, zeta_O]``; distances divided by 100 m, speeds by 5 m/s, angles by pi. Obstacles are
  sorted nearest first; absent ones sit "far away" (distance 2 x workspace radius, zeros elsewhere).
* Reward (Eqs. 9-12) from :func:`navlab.envs.usv.reward.reward_terms`, given the hull's speed
  over ground: the course term R_TC fades out below ``RewardConfig.tc_full_speed`` (0.2 m/s), so a
  vessel at rest does not earn it (chi_T of a vessel at rest is undefined; ``tc_full_speed=0``
  restores the old fallback to the heading below 0.05 m/s at full reward).
* Collisions are detected by pymunk collision handlers (hull vs. buoy/vessel shapes).
* Episode end: terminated on a collision, on reaching the target (``target_radius``) or on leaving
  the workspace; truncated at the scenario's ``max_steps``.

Registered as ``gymnasium.make("navlab/USV-CA1-v0")`` (and ``-CA2-``, ``-CA3-``); other
:class:`USVParams` fields as keywords (``allocation="direct"``, ``disturbance=True``, ...).
``step()`` and ``render()`` before ``reset()`` raise ``RuntimeError`` (there is no sea yet).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields, is_dataclass
import math
from typing import Any

import gymnasium as gym
import numpy as np
import pymunk
from gymnasium import spaces

from navlab.envs import _validate as check
from navlab.envs.usv.allocation import ALLOCATION_MODES, AllocationParams, make_allocator
from navlab.envs.usv.disturbances import Disturbance, DisturbanceParams
from navlab.envs.usv.reward import RewardConfig, reward_terms
from navlab.envs.usv.scenarios import Layout, ScenarioConfig, sample_layout, scenario_config

HULL_TYPE, OBSTACLE_TYPE = 1, 2
D_SCALE, V_SCALE = 100.0, 5.0


@dataclass(frozen=True)
class HullParams:
    """Rigid body and damping of the WAM-V (VRX figures where public, ours otherwise).

    Damping acts in the body frame: X = -(x_u + x_uu |u|) u, Y = -(y_v + y_vv |v|) v,
    N = -(n_r + n_rr |r|) r. x_u, x_uu, y_v, n_r are VRX's; y_vv, n_rr are our choice.
    """

    mass: float = 180.0  # kg (VRX)
    izz: float = 446.0  # kg m^2 (VRX)
    length: float = 4.9  # m
    beam: float = 2.4  # m
    x_u: float = 51.3
    x_uu: float = 72.4
    y_v: float = 40.0
    y_vv: float = 200.0
    n_r: float = 400.0
    n_rr: float = 200.0

    def __post_init__(self) -> None:
        for name in ("mass", "izz", "length", "beam"):
            check.number("HullParams", name, getattr(self, name), low=0.0, low_open=True)
        for name in ("x_u", "x_uu", "y_v", "y_vv", "n_r", "n_rr"):
            check.number("HullParams", name, getattr(self, name), low=0.0)

    def as_dict(self) -> dict:
        return {k: float(v) for k, v in asdict(self).items()}


#: ``USVParams`` fields that :meth:`USVParams.as_dict` records under another key (the key the
#: shipped agents' records use): field -> key.
AS_DICT_RENAMED = {"vessel_length": "vessel_size", "vessel_beam": "vessel_size"}


@dataclass(frozen=True)
class USVParams:
    """Everything that defines the problem an agent is trained on (recorded with pretrained agents).

    Validated on construction (a ``ValueError`` naming the field): the scenario is one of CA1-CA3,
    ``allocation`` is one of ``"qp"`` (default: the action is the wrench of Eq. 2, allocated by Eq. 1),
    ``"slsqp"`` (same meaning, the paper's slower solver) or ``"direct"`` (thruster forces),
    ``disturbance`` a bool, ``dt_agent`` and the radii and sizes finite and > 0, ``n_substeps`` an
    integer >= 1, ``tau_max`` three finite numbers > 0;
    ``reward``, ``hull``, ``thrust`` and ``disturbance_params`` are the dataclasses named (each
    validates its own fields).
    """

    scenario: str = "CA1"
    reward: RewardConfig = field(default_factory=RewardConfig)
    allocation: str = "qp"
    disturbance: bool = False
    dt_agent: float = 1.0
    n_substeps: int = 5
    target_radius: float = 5.0  # m, "target reached" (our choice)
    buoy_radius: float = 1.0  # m (our choice)
    vessel_length: float = 4.9  # m, the other vessels are WAM-V sized boxes
    vessel_beam: float = 2.4
    tau_max: tuple[float, float, float] = (400.0, 250.0, 400.0)  # N, N, N m for action = 1
    hull: HullParams = field(default_factory=HullParams)
    thrust: AllocationParams = field(default_factory=AllocationParams)
    disturbance_params: DisturbanceParams = field(default_factory=DisturbanceParams)

    def __post_init__(self) -> None:
        o = "USVParams"
        check.set_field(self, "scenario", scenario_config(self.scenario).name)  # raises on an unknown scenario
        if self.allocation not in ALLOCATION_MODES:
            raise ValueError(f"allocation must be one of {', '.join(map(repr, ALLOCATION_MODES))}, "
                             f"got {self.allocation!r}")
        check.set_field(self, "disturbance", check.flag(o, "disturbance", self.disturbance))
        for name, kind in (("reward", RewardConfig), ("hull", HullParams), ("thrust", AllocationParams),
                           ("disturbance_params", DisturbanceParams)):
            if not isinstance(getattr(self, name), kind):
                raise TypeError(f"{o}.{name} must be a {kind.__name__}, got {type(getattr(self, name)).__name__}")
        try:
            check.number(o, "dt_agent", self.dt_agent, low=0.0, low_open=True)
            check.integer(o, "n_substeps", self.n_substeps, low=1)
        except ValueError as err:
            raise ValueError(f"dt_agent must be > 0 and n_substeps >= 1: {err}") from None
        for name in ("target_radius", "buoy_radius", "vessel_length", "vessel_beam"):
            check.number(o, name, getattr(self, name), low=0.0, low_open=True)
        check.set_field(self, "tau_max", check.numbers(o, "tau_max", self.tau_max, 3, low=0.0, low_open=True))

    def as_dict(self) -> dict:
        """Every field, JSON-able (recorded with pretrained agents and compared on loading).

        Generated from the fields, so a new field is recorded: nested dataclasses through their
        own ``as_dict``, tuples as lists. Three rules keep the records' layout: ``vessel_length``
        and ``vessel_beam`` are recorded together as ``vessel_size``; ``disturbance_params`` is
        ``None`` when ``disturbance`` is off (the parameters are then not in force); and
        ``scenario_config`` adds the scenario's geometry and limits.
        """
        out: dict = {}
        for f in fields(self):
            if f.name in AS_DICT_RENAMED:
                continue
            value = getattr(self, f.name)
            if is_dataclass(value):
                value = value.as_dict() if hasattr(value, "as_dict") else asdict(value)
            elif isinstance(value, tuple):
                value = list(value)
            out[f.name] = value
        out["vessel_size"] = [self.vessel_length, self.vessel_beam]
        if not self.disturbance:
            out["disturbance_params"] = None
        out["scenario_config"] = scenario_config(self.scenario).as_dict()
        return out


def _wrap(a: np.ndarray | float) -> np.ndarray | float:
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def _wrap_f(a: float) -> float:
    """Wrap a float angle to [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


class USVEnv(gym.Env):
    """WAM-V collision avoidance, scenarios CA1-CA3 of the study (see module docstring).

    Args:
        params: the problem (:class:`USVParams`); or give its fields as keyword overrides.
        curriculum_episodes: number of first episodes without obstacles (training curriculum).
        render_mode: ``None`` or ``"rgb_array"`` (scene, path coloured by reward, return so far).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}
    #: The env contract's 10 000-step fuzz (tests/test_env_contract.py) runs the cheap direct mode; the
    #: default "qp" allocation is fuzzed in tests/test_ch04_env.py (1 500 steps per scenario, with wind).
    contract_fuzz_kwargs = {"allocation": "direct"}

    def __init__(
        self,
        params: USVParams | None = None,
        *,
        curriculum_episodes: int = 0,
        render_mode: str | None = None,
        **overrides: Any,
    ) -> None:
        if params is None:
            params = USVParams(**overrides)
        elif overrides:
            raise TypeError("give either params or keyword overrides, not both")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if not isinstance(params, USVParams):
            raise TypeError(f"params must be a USVParams, got {type(params).__name__}")
        try:
            check.integer("USVEnv", "curriculum_episodes", curriculum_episodes, low=0)
        except ValueError as err:
            raise ValueError(f"curriculum_episodes must be >= 0: {err}") from None
        self.params = params
        self.cfg: ScenarioConfig = scenario_config(params.scenario)
        self.render_mode = render_mode
        self.curriculum_episodes = int(curriculum_episodes)
        self.episodes_started = 0
        self.allocator = make_allocator(params.allocation, params.thrust)  # None for "direct"
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        n = self.cfg.n_slots
        dmax = 2 * self.cfg.workspace_radius / D_SCALE
        low = [0.0, -1.0] + [0.0, -1.0, 0.0, -1.0, -1.0] * n
        high = [dmax + 1.0, 1.0] + [dmax, 1.0, 2.0, 1.0, 1.0] * n
        self.observation_space = spaces.Box(np.array(low, np.float32), np.array(high, np.float32), dtype=np.float32)
        self._far = 2 * self.cfg.workspace_radius
        self.space: pymunk.Space | None = None

    # ---------------------------------------------------------------- world
    def _build_world(self, layout: Layout) -> None:
        p = self.params
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        hull = pymunk.Body(p.hull.mass, p.hull.izz)
        hull.position = tuple(layout.start)
        hull.angle = layout.heading
        hshape = pymunk.Poly.create_box(hull, (p.hull.length, p.hull.beam))
        hshape.collision_type = HULL_TYPE
        space.add(hull, hshape)
        self.hull = hull
        self.buoy_pos = np.asarray(layout.buoys, dtype=float).reshape(-1, 2)
        for b in self.buoy_pos:
            shape = pymunk.Circle(space.static_body, p.buoy_radius, offset=tuple(b))
            shape.collision_type = OBSTACLE_TYPE
            space.add(shape)
        self.vessels: list[pymunk.Body] = []
        for pos, vel in zip(layout.vessel_pos, layout.vessel_vel):
            body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            body.position = tuple(pos)
            body.velocity = tuple(vel)
            body.angle = float(np.arctan2(vel[1], vel[0]))
            shape = pymunk.Poly.create_box(body, (p.vessel_length, p.vessel_beam))
            shape.collision_type = OBSTACLE_TYPE
            space.add(body, shape)
            self.vessels.append(body)
        self._zero_vel = np.zeros_like(self.buoy_pos)
        self.collided = False

        def _begin(arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
            self.collided = True

        space.on_collision(HULL_TYPE, OBSTACLE_TYPE, begin=_begin)
        self.space = space

    def _obstacles(self) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities (world, m and m/s) of all present obstacles, shape (k, 2)."""
        if self._zero_vel.shape != self.buoy_pos.shape:
            self._zero_vel = np.zeros_like(self.buoy_pos)
        if not self.vessels:
            return self.buoy_pos, self._zero_vel
        vp = [np.array(b.position) for b in self.vessels]
        vv = [np.array(b.velocity) for b in self.vessels]
        pos = np.vstack([self.buoy_pos] + [p[None] for p in vp]) if vp else self.buoy_pos
        vel = np.vstack([np.zeros_like(self.buoy_pos)] + [v[None] for v in vv]) if vv else np.zeros_like(self.buoy_pos)
        return pos.reshape(-1, 2), vel.reshape(-1, 2)

    # ---------------------------------------------------------------- observation, Eqs. 3-8
    def _observe(self) -> np.ndarray:
        px, py = self.hull.position
        vx, vy = self.hull.velocity
        psi = self.hull.angle
        tx, ty = self.target[0] - px, self.target[1] - py
        d_t = math.hypot(tx, ty)  # Eq. 4
        psi_t = _wrap_f(math.atan2(ty, tx) - psi)  # Eq. 5
        obs = [d_t / D_SCALE, psi_t / math.pi]
        pos, vel = self._obstacles()
        d_vec = pos - np.array([px, py])
        dist = np.hypot(d_vec[:, 0], d_vec[:, 1])
        order = np.argsort(dist, kind="stable")[: self.cfg.n_slots]
        own_course = math.atan2(vy, vx)
        for k in order.tolist():
            dx, dy = float(d_vec[k, 0]), float(d_vec[k, 1])
            ox, oy = float(vel[k, 0]), float(vel[k, 1])
            rx, ry = ox - vx, oy - vy  # Eq. 6
            psi_o = _wrap_f(math.atan2(dy, dx) - psi)
            chi_o = _wrap_f(math.atan2(ry, rx) - math.atan2(-dy, -dx))  # Eq. 7
            zeta_o = _wrap_f(math.atan2(oy, ox) - own_course)  # Eq. 8
            obs += [min(float(dist[k]), self._far) / D_SCALE, psi_o / math.pi,
                    min(math.hypot(rx, ry), 10.0) / V_SCALE, chi_o / math.pi, zeta_o / math.pi]
        for _ in range(self.cfg.n_slots - len(order)):
            obs += [self._far / D_SCALE, 0.0, 0.0, 0.0, 0.0]
        out = np.asarray(obs, dtype=np.float32)
        return np.clip(out, self.observation_space.low, self.observation_space.high)

    def chi_t(self) -> float:
        """Heading error chi_T: velocity direction (heading when nearly still) vs. target direction.

        Below 0.05 m/s the velocity direction is meaningless and the heading is used; the reward then
        scales R_TC by the speed (``RewardConfig.tc_full_speed``), so that fallback earns little."""
        vw = np.array(self.hull.velocity)
        dT = self.target - np.array(self.hull.position)
        course = np.arctan2(vw[1], vw[0]) if np.hypot(*vw) > 0.05 else self.hull.angle
        return float(_wrap(course - np.arctan2(dT[1], dT[0])))

    def speed(self) -> float:
        """Speed over ground of the hull, m/s (scales the course reward, ``RewardConfig.tc_full_speed``)."""
        vx, vy = self.hull.velocity
        return math.hypot(vx, vy)

    def obstacle_distances(self) -> np.ndarray:
        pos, _ = self._obstacles()
        return np.hypot(*(pos - np.array(self.hull.position)).T).reshape(-1)

    # ---------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        """Draw a new scenario variation from the env's RNG (``seed`` fixes it).

        The first ``curriculum_episodes`` resets give an obstacle-free sea (§2.2.4);
        ``options={"with_obstacles": bool}`` overrides that for one episode.
        """
        super().reset(seed=seed)
        with_obstacles = self.episodes_started >= self.curriculum_episodes
        if options and "with_obstacles" in options:
            with_obstacles = bool(options["with_obstacles"])
        self.episodes_started += 1
        layout = sample_layout(self.cfg, self.np_random, with_obstacles=with_obstacles)
        self.layout = layout
        self.target = layout.target.copy()
        self._build_world(layout)
        if self.allocator is not None:
            self.allocator.reset()
        self.disturbance = Disturbance(self.params.disturbance_params, self.np_random) if self.params.disturbance else None
        self.t = 0.0
        self.steps = 0
        self.stopped = False
        self.path = [np.array(self.hull.position)]
        self.obstacle_path = [self._obstacles()[0].copy()]
        self.rewards: list[float] = []
        self.last_thrust = np.zeros(3)
        return self._observe(), {"with_obstacles": with_obstacles}

    def _thrust(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Thruster forces u (N) and azimuths delta (rad) for an action."""
        p = self.params.thrust
        a = np.clip(np.asarray(action, dtype=float).reshape(3), -1.0, 1.0)
        if self.allocator is None:  # direct thruster commands
            u = np.where(a >= 0, a * p.u_max, -a * p.u_min)
            return u, np.zeros(3)
        tau = a * np.asarray(self.params.tau_max)
        u, delta, _ = self.allocator.allocate(tau)
        return u, delta

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        """One agent step of ``dt_agent`` seconds.

        Raises ``ValueError`` for an action outside ``action_space`` (NaN or infinity, a shape other
        than (3,), a value outside [-1, 1]) and ``RuntimeError`` before the first ``reset()``.
        """
        if self.space is None:
            raise RuntimeError("call reset() before step()")
        action = check.box_action(self.action_space, action)
        p, h = self.params, self.params.hull
        u, delta = self._thrust(action)
        lay = p.thrust.layout
        ang = np.asarray(lay.alpha) + delta
        fx, fy = u * np.cos(ang), u * np.sin(ang)
        self.last_thrust = p.thrust.layout.b_matrix(delta) @ u
        dt = p.dt_agent / p.n_substeps
        hull = self.hull
        points = list(zip(lay.x, lay.y))
        forces = list(zip(fx.tolist(), fy.tolist()))
        for _ in range(p.n_substeps):
            c, s = math.cos(hull.angle), math.sin(hull.angle)
            vx, vy = hull.velocity
            ub, vb = c * vx + s * vy, -s * vx + c * vy
            r = hull.angular_velocity
            X = -(h.x_u + h.x_uu * abs(ub)) * ub  # body-frame damping
            Y = -(h.y_v + h.y_vv * abs(vb)) * vb
            N = -(h.n_r + h.n_rr * abs(r)) * r
            if self.disturbance is not None:
                dX, dY, dN = self.disturbance.force(self.t, hull.angle, np.array([vx, vy]))
                X, Y, N = X + dX, Y + dY, N + dN
                self.disturbance.advance(dt)
            hull.apply_force_at_local_point((X, Y), (0.0, 0.0))
            hull.torque += N
            for force, point in zip(forces, points):  # each thruster at its mounting point
                hull.apply_force_at_local_point(force, point)
            self.space.step(dt)
            self.t += dt
        self.steps += 1
        self._stop_rule()
        pw = np.array(hull.position)
        self.path.append(pw)
        self.obstacle_path.append(self._obstacles()[0].copy())
        outcome = None
        if self.collided:
            outcome = "collision"
        elif np.hypot(*(self.target - pw)) <= p.target_radius:
            outcome = "target_reached"
        elif np.hypot(*pw) > self.cfg.workspace_radius:
            outcome = "exited_workspace"
        truncated = outcome is None and self.steps >= self.cfg.max_steps
        if truncated:
            outcome = "step_limit"
        terms = reward_terms(self.chi_t(), self.obstacle_distances(), p.reward, outcome=outcome,
                             speed=self.speed())  # chi_T at rest: R_TC scaled by the speed (reward.py)
        reward = float(terms.total)
        self.rewards.append(reward)
        terminated = outcome in ("collision", "target_reached", "exited_workspace")
        info = {
            "outcome": outcome,
            "reward_terms": terms,
            "thrust": u,
            "azimuth": delta,
        }
        return self._observe(), reward, terminated, truncated, info

    def _stop_rule(self) -> None:
        """CA3: when two obstacles come within ``stop_distance``, the dynamic ones stop."""
        if not self.vessels or self.stopped:
            return
        pos, _ = self._obstacles()
        if len(pos) < 2:
            return
        diff = pos[:, None, :] - pos[None, :, :]
        d = np.hypot(diff[..., 0], diff[..., 1])
        np.fill_diagonal(d, np.inf)
        if np.min(d) < self.cfg.stop_distance:
            for b in self.vessels:
                b.velocity = (0.0, 0.0)
            self.stopped = True

    # ---------------------------------------------------------------- render
    def render(self) -> np.ndarray | None:
        """An ``(H, W, 3)`` uint8 frame: workspace, obstacles, the path coloured by reward, the
        return so far (``None`` unless ``render_mode="rgb_array"``).

        Raises ``RuntimeError`` before the first ``reset()``: the scenario variation (start, target,
        obstacles) is drawn at reset, so there is nothing to draw yet.
        """
        if self.render_mode != "rgb_array":
            return None
        if self.space is None:
            raise RuntimeError("call reset() before render(): the start, target and obstacles are drawn at reset")
        from navlab.envs.usv.draw import render_frame  # matplotlib only when drawing

        return render_frame(self)

    def episode_record(self) -> dict:
        """The episode so far: paths, per-step rewards, obstacles (plain arrays, for plotting)."""
        if self.space is None:
            raise RuntimeError("call reset() before episode_record(): no episode has started")
        return {
            "scenario": self.cfg.name,
            "workspace_radius": self.cfg.workspace_radius,
            "path": np.array(self.path),
            "rewards": np.array(self.rewards),
            "obstacle_path": np.array(self.obstacle_path),
            "n_buoys": len(self.buoy_pos),
            "start": self.layout.start,
            "target": self.target,
            "target_radius": self.params.target_radius,
            "buoy_radius": self.params.buoy_radius,
        }
