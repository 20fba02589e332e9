"""Scenario generation for CA1-CA3, as §2.2.4 of the study describes it.

Frame: world x/y in metres, the scenario centre at the origin, angles counter-clockwise.
Angular sectors the paper gives for obstacles (-5° ... +112.5°, "head-on or from the right")
are measured from the centre->goal line towards starboard, i.e. clockwise in our frame.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from navlab.envs import _validate as check

SCENARIOS: tuple[str, ...] = ("CA1", "CA2", "CA3")


@dataclass(frozen=True)
class ScenarioConfig:
    """Geometry and limits of one scenario.

    Attributes:
        name: "CA1", "CA2" or "CA3".
        start_radius: the WAM-V starts on this circle (m); the target is diametrically opposite.
        buoy_ring: radius of the circle the square of buoy positions is inscribed in (m).
        n_buoys: (min, max) number of static buoys.
        n_vessels: number of dynamic obstacles.
        workspace_radius: leaving this circle ends the episode (m).
        max_steps: step limit (agent steps of ``dt_agent`` seconds).
        n_slots: obstacle slots in the observation (absent ones are placed far away).
    """

    name: str
    start_radius: float = 60.0
    buoy_ring: float = 30.0
    n_buoys: tuple[int, int] = (1, 3)
    n_vessels: int = 0
    vessel_sector_deg: tuple[float, float] = (-5.0, 112.5)
    vessel_speed: tuple[float, float] = (0.25, 2.25)
    second_vessel_radius: float = 100.0
    second_vessel_course_dev_deg: float = 20.0
    stop_distance: float = 8.0
    workspace_radius: float = 100.0
    max_steps: int = 300
    n_slots: int = 3

    def __post_init__(self) -> None:
        o = "ScenarioConfig"
        check.choice(o, "name", self.name, SCENARIOS)
        for name in ("start_radius", "second_vessel_radius", "workspace_radius"):
            check.number(o, name, getattr(self, name), low=0.0, low_open=True)
        for name in ("buoy_ring", "stop_distance", "second_vessel_course_dev_deg"):
            check.number(o, name, getattr(self, name), low=0.0)
        lo, hi = (check.integer(o, f"n_buoys[{i}]", v, low=0, high=5)
                  for i, v in enumerate(check.sequence(o, "n_buoys", self.n_buoys, 2)))
        if lo > hi:
            raise ValueError(f"{o}.n_buoys must be (min, max) with min <= max, got {self.n_buoys!r}")
        check.set_field(self, "n_buoys", (lo, hi))
        check.integer(o, "n_vessels", self.n_vessels, low=0)
        check.integer(o, "max_steps", self.max_steps, low=1)
        check.integer(o, "n_slots", self.n_slots, low=1)
        sector = check.numbers(o, "vessel_sector_deg", self.vessel_sector_deg, 2)
        speed = check.numbers(o, "vessel_speed", self.vessel_speed, 2, low=0.0)
        for name, (a, b) in (("vessel_sector_deg", sector), ("vessel_speed", speed)):
            if a > b:
                raise ValueError(f"{o}.{name} must be (min, max) with min <= max, got {(a, b)!r}")
        check.set_field(self, "vessel_sector_deg", sector)
        check.set_field(self, "vessel_speed", speed)

    def as_dict(self) -> dict:
        return asdict(self)


def scenario_config(name: str) -> ScenarioConfig:
    """The study's CA1, CA2 or CA3 (§2.2.4); any other name raises ``ValueError`` listing them."""
    if not isinstance(name, str):
        raise ValueError(f"unknown scenario {name!r}; valid scenarios are: {', '.join(SCENARIOS)}")
    key = name.upper()
    if key == "CA1":
        return ScenarioConfig("CA1", n_buoys=(1, 3), n_vessels=0, workspace_radius=100.0, max_steps=300, n_slots=3)
    if key == "CA2":
        return ScenarioConfig("CA2", n_buoys=(0, 0), n_vessels=1, workspace_radius=100.0, max_steps=300, n_slots=1)
    if key == "CA3":
        return ScenarioConfig("CA3", n_buoys=(1, 1), n_vessels=2, workspace_radius=280.0, max_steps=600, n_slots=3)
    raise ValueError(f"unknown scenario {name!r}; valid scenarios are: {', '.join(SCENARIOS)}")


def buoy_positions(cfg: ScenarioConfig) -> np.ndarray:
    """The five candidate buoy positions: the centre and the vertices of a square inscribed in the
    ``buoy_ring`` circle (vertices at 45°, 135°, ...). Shape (5, 2), metres."""
    ang = np.deg2rad([45.0, 135.0, 225.0, 315.0])
    ring = cfg.buoy_ring * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    return np.vstack([[0.0, 0.0], ring])


@dataclass
class Layout:
    """One sampled episode: start, target, initial heading and obstacles."""

    start: np.ndarray
    target: np.ndarray
    heading: float
    buoys: np.ndarray  # (nb, 2)
    vessel_pos: np.ndarray  # (nv, 2)
    vessel_vel: np.ndarray  # (nv, 2)


def sample_layout(cfg: ScenarioConfig, rng: np.random.Generator, with_obstacles: bool = True) -> Layout:
    """Draw one scenario variation (§2.2.4). ``with_obstacles=False`` is the curriculum's empty sea."""
    theta = rng.uniform(-np.pi, np.pi)
    start = cfg.start_radius * np.array([np.cos(theta), np.sin(theta)])
    target = -start
    goal_dir = theta + np.pi  # direction centre -> goal
    heading = goal_dir + rng.uniform(-np.pi / 18, np.pi / 18)  # our choice: bow roughly to the target
    buoys = np.zeros((0, 2))
    vpos = np.zeros((0, 2))
    vvel = np.zeros((0, 2))
    if with_obstacles:
        lo, hi = cfg.n_buoys
        nb = int(rng.integers(lo, hi + 1)) if hi > 0 else 0
        if nb:
            idx = rng.choice(5, size=nb, replace=False)
            buoys = buoy_positions(cfg)[np.sort(idx)]
        pos, vel = [], []
        for k in range(cfg.n_vessels):
            phi = np.deg2rad(rng.uniform(*cfg.vessel_sector_deg))
            ang = goal_dir - phi  # starboard-positive sector
            radius = cfg.start_radius if k == 0 else cfg.second_vessel_radius
            p = radius * np.array([np.cos(ang), np.sin(ang)])
            course = ang + np.pi
            if k > 0:
                course += np.deg2rad(rng.uniform(-cfg.second_vessel_course_dev_deg, cfg.second_vessel_course_dev_deg))
            speed = rng.uniform(*cfg.vessel_speed)
            pos.append(p)
            vel.append(speed * np.array([np.cos(course), np.sin(course)]))
        if pos:
            vpos, vvel = np.array(pos), np.array(vel)
    return Layout(start, target, float(heading), buoys, vpos, vvel)
