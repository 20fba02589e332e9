"""Chapter 02's flights: the reference policies, flights from fixed starts, the scripted scenes (Figs. 39-40)
and the ultrasonic filter of Table 1.

* **References** on the same fixed starts: random actions, straight flight (the centre cell), and a reactive
  rule (fly to the freest cell of the current image, ties to the smaller turn); :func:`model_policy` flies
  an SB3 model greedily.
* **Scripted scenes** like Figs. 39-40: one tree straight ahead; two trees with a gap ahead
  (:func:`fly_scene`, on the env of a :class:`~navlab.experiments.ch02_config.Ch02Config`).
* **Ultrasonic** (Table 1): the simulated HC-SR04 and the filter in both readings of "previous value", at the
  paper's distances 35-450 cm (the paper goes beyond the sensor's 400 cm spec).
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass, replace
from typing import Any, Callable, Sequence

import numpy as np
import pandas as pd
import torch

from navlab.envs.aero import AeroForestEnv, World, load_map
from navlab.envs.aero.ultrasonic import HCSR04, UltrasonicFilter
from navlab.experiments.ch02_config import PAPER_DISTANCES_CM, STUDY, Ch02Config, env_params_for
from navlab.papers import table as paper_table
from navlab.paths import data_path

__all__ = ["Policy", "random_policy", "straight_policy", "reactive_policy", "model_policy", "q_reward_ranking", "Flight", "fly",
           "evaluate", "scene_world", "scene_env", "fly_scene", "scene_offsets", "scene_success", "ultrasonic_table",
           "ultrasonic_summary", "tracking_trace", "reading_time_bound"]


# ----------------------------------------------------------------------------------------------
# policies and flights
Policy = Callable[[np.ndarray, AeroForestEnv], int]


def random_policy(seed: int) -> Policy:
    rng = np.random.default_rng(seed)
    return lambda obs, env: int(rng.integers(env.action_space.n))


def straight_policy(obs: np.ndarray, env: AeroForestEnv) -> int:
    """Always the centre cell: fly straight and level."""
    n = env.params.grid
    return (n // 2) * n + n // 2


def reactive_policy(obs: np.ndarray, env: AeroForestEnv) -> int:
    """Fly to the freest cell of the current image (the cell whose share of far pixels is largest);
    ties go to the cell nearest the centre (the smallest turn and climb)."""
    p = env.params
    depth = obs[0].astype(float) / 255.0 * p.max_range
    share = env.cell_rewards(depth).ravel()
    n = p.grid
    j, i = np.divmod(np.arange(n * n), n)
    centre_dist = np.hypot(i - n // 2, j - n // 2)
    return int(np.lexsort((centre_dist, -share))[0])


def model_policy(model: Any) -> Policy:
    """The greedy policy of an SB3 DQN: ``model.predict(obs, deterministic=True)``, bit for bit, without its
    per-call bookkeeping (:func:`navlab.agents.sb3.inference.greedy_q_policy`; half of an evaluation's time
    went there). Sets torch to one thread (the kit's rule): on a shared 2-core machine a second inference
    thread made each small forward pass ~30× slower."""
    from navlab.agents.sb3.inference import greedy_q_policy

    torch.set_num_threads(1)
    act = greedy_q_policy(model)
    return lambda obs, env: act(obs)


@dataclass
class Flight:
    start: int
    distance: float
    steps: int
    collided: bool
    hit: str
    ret: float
    trajectory: np.ndarray


def fly(policy: Policy, env: AeroForestEnv, start: int | None = None, options: dict | None = None) -> Flight:
    """One flight from fixed start ``start`` (or explicit reset ``options``) until a collision or
    the step limit."""
    opts = dict(options or {})
    if start is not None:
        opts["start"] = start
    obs, info = env.reset(options=opts)
    ret, done = 0.0, False
    while not done:
        obs, r, term, trunc, info = env.step(policy(obs, env))
        ret += r
        done = term or trunc
    return Flight(-1 if start is None else start, info["distance"], info["steps"], info["collided"], info["hit"], ret,
                  np.asarray(env.trajectory))


def evaluate(policy: Policy, env: AeroForestEnv, starts: Sequence[int], progress: bool = False,
             desc: str = "flights") -> pd.DataFrame:
    """One row per start: distance flown (m), steps, collided, hit, return, and ``reach_m``, the
    largest distance from the start (a policy that circles in a clearing flies far but reaches little)."""
    from tqdm.auto import tqdm

    rows = []
    for s in tqdm(list(starts), desc=desc, disable=not progress, leave=False):
        f = fly(policy, env, s)
        reach = float(np.max(np.hypot(f.trajectory[:, 0] - f.trajectory[0, 0], f.trajectory[:, 1] - f.trajectory[0, 1])))
        rows.append({"start": s, "distance_m": f.distance, "steps": f.steps, "collided": f.collided,
                     "collision_free": not f.collided, "hit": f.hit, "return": f.ret, "reach_m": reach})
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------------------------
# scripted scenes (Figs. 39–40)
def scene_world(scene: str, offset: float = 0.0) -> World:
    """The scripted scenes of ``data/maps/ch02_<scene>.json``, shifted sideways by ``offset`` m:
    ``"one_tree"`` (one tree 12 m straight ahead, like Fig. 39) and ``"two_trees"`` (two trees 12 m
    ahead with a 2 m gap, like Fig. 40). The drone starts at (0, 0) flying along +x; no walls."""
    if scene not in ("one_tree", "two_trees"):
        raise ValueError(f"scene must be 'one_tree' or 'two_trees', got {scene!r}")
    w = load_map(str(data_path("maps", f"ch02_{scene}.json")))
    w.cylinders[:, 1] += offset
    return w


def scene_env(scene: str, offset: float, cfg: Ch02Config) -> AeroForestEnv:
    """The env of ``cfg`` (its image size) on :func:`scene_world`, 30 steps long."""
    return AeroForestEnv(replace(env_params_for(cfg), max_steps=30), world=scene_world(scene, offset))


def fly_scene(policy: Policy, scene: str, offset: float, cfg: Ch02Config) -> Flight:
    """Fly 30 steps (30 m) from (0, 0) heading +x: success = no collision and past the trees (x > 14 m)."""
    env = scene_env(scene, offset, cfg)
    return fly(policy, env, options={"xy": (0.0, 0.0), "yaw": 0.0})


def scene_offsets(n: int) -> np.ndarray:
    return np.linspace(-0.6, 0.6, n) if n > 1 else np.zeros(1)


def scene_success(f: Flight) -> bool:
    return (not f.collided) and bool(np.max(f.trajectory[:, 0]) > 14.0)


# ----------------------------------------------------------------------------------------------
# ultrasonic (Table 1)
def ultrasonic_table(repeats: int, readings: int = 40, warmup: int = 10, seed: int = 0,
                     sensor: HCSR04 | None = None) -> pd.DataFrame:
    """Ours at Table 1's distances, for both readings of "previous value".

    Each repeat: a fresh sensor and filter, ``readings`` filtered readings (five pings each) of a
    static object; the estimate is the mean output after ``warmup`` readings. Columns: reference,
    dist_real_cm, repeat, dist_est_cm, error_cm, error_pct, cost_time_s (simulated acquisition time
    of one reading), cpu_time_s (our filter's measured compute time per reading).
    """
    rows = []
    for ref in ("output", "median"):
        for d in PAPER_DISTANCES_CM:
            for r in range(repeats):
                rng = np.random.default_rng([seed, d, r])
                s = copy.deepcopy(sensor) if sensor is not None else HCSR04()
                f = UltrasonicFilter(0.3, reference=ref)
                outs, costs, cpu = [], [], 0.0
                for _ in range(readings):
                    pings, cost = s.pings(d, rng)
                    t0 = time.perf_counter()
                    out = f.update(pings)
                    cpu += time.perf_counter() - t0
                    outs.append(out)
                    costs.append(cost)
                est = float(np.mean(outs[warmup:]))
                rows.append({"reference": ref, "dist_real_cm": d, "repeat": r, "dist_est_cm": est,
                             "error_cm": abs(est - d), "error_pct": 100 * abs(est - d) / d,
                             "cost_time_s": float(np.mean(costs)), "cpu_time_s": cpu / readings})
    return pd.DataFrame(rows)


def ultrasonic_summary(raw: pd.DataFrame) -> pd.DataFrame:
    """Ours (mean ± std over repeats) beside the paper's Table 1 rows."""
    paper = paper_table(STUDY, "table1")
    g = raw.groupby(["reference", "dist_real_cm"])
    ours = g.agg(dist_est_cm=("dist_est_cm", "mean"), error_cm=("error_cm", "mean"),
                 error_pct=("error_pct", "mean"), error_pct_std=("error_pct", "std"),
                 cost_time_s=("cost_time_s", "mean"), cpu_time_s=("cpu_time_s", "mean")).reset_index()
    ours = ours.merge(paper.rename(columns={c: f"paper_{c}" for c in paper.columns if c != "dist_real_cm"}),
                      on="dist_real_cm", how="left")
    ours["beyond_spec"] = ours["dist_real_cm"] > 400
    return ours


def tracking_trace(reference: str, speed_cm_s: float = -100.0, start_cm: float = 300.0, readings: int = 40,
                   seed: int = 0) -> pd.DataFrame:
    """An object approaching at ``speed_cm_s``: true distance, median of the pings and filter output
    per reading (the 0.3 cm clamp lags behind anything faster than 0.3 cm per reading)."""
    rng = np.random.default_rng(seed)
    s, f = HCSR04(), UltrasonicFilter(0.3, reference=reference)
    t, rows = 0.0, []
    for k in range(readings):
        d = max(start_cm + speed_cm_s * t, 3.0)
        pings, cost = s.pings(d, rng)
        out = f.update(pings)
        rows.append({"reading": k, "time_s": t, "true_cm": d, "median_cm": float(np.median(pings)), "output_cm": out})
        t += cost
    return pd.DataFrame(rows)


def reading_time_bound(distance_cm: float | None = None, pings: int = 5) -> float:
    """The simulated duration of one filtered reading at ``distance_cm`` (default: Table 1's farthest, 450 cm):
    ``pings`` × (echo time + trigger + settle) of :class:`~navlab.envs.aero.ultrasonic.HCSR04`'s defaults.
    The duration has no noise, so this is what every reading at that distance costs."""
    s = HCSR04()
    d = max(PAPER_DISTANCES_CM) if distance_cm is None else distance_cm
    return pings * (s.echo_time_us(d) * 1e-6 + s.trigger_s + s.settle_s)


# ----------------------------------------------------------------------------------------------
# does Q know the reward? (#21: the skill behind Fig. 34's rising Q)
def q_reward_ranking(q_fn: Callable[[np.ndarray], np.ndarray], env: AeroForestEnv, starts: Sequence[int],
                     seed: int = 0, max_steps: int = 100) -> pd.DataFrame:
    """How well ``q_fn``'s 25 action values rank the actions as the depth-cell reward does, on the states of
    greedy flights (the action with the largest Q) from ``starts``, at most ``max_steps`` states each.

    Per state: Spearman's ρ between Q(s, ·) and the reward each action's cell would give (``env.cell_rewards()``,
    raveled as the actions are), and the **shuffled-reward control**: ρ between Q(s, ·) and the same 25 rewards in
    a random order (a fresh permutation per state, from ``seed``). A learner that has learnt which cells are free
    scores well above its control; one that has not (an untrained network, a Q that ignores the image) scores
    about as its control, near 0. States whose cells all give the same reward (ρ undefined) are left out.

    Args:
        q_fn: observation -> Q-values, shape (25,) (e.g. ``lambda o: q_values(model, o)[0].numpy()``).
        env: the chapter's env; starts: its fixed start indices; seed: the permutations' generator;
        max_steps: states taken per flight.

    Returns:
        One row per state: ``start``, ``step``, ``rho``, ``rho_shuffled``.
    """
    from scipy.stats import spearmanr

    rng = np.random.default_rng(seed)
    rows = []
    for start in starts:
        obs, _ = env.reset(options={"start": int(start)})
        for step in range(int(max_steps)):
            q = np.asarray(q_fn(obs), dtype=float).ravel()
            r = env.cell_rewards().ravel()
            if np.ptp(r) > 0 and np.ptp(q) > 0:
                rows.append({"start": int(start), "step": step, "rho": float(spearmanr(q, r).statistic),
                             "rho_shuffled": float(spearmanr(q, rng.permutation(r)).statistic)})
            obs, _, term, trunc, _ = env.step(int(np.argmax(q)))
            if term or trunc:
                break
    return pd.DataFrame(rows, columns=["start", "step", "rho", "rho_shuffled"])
