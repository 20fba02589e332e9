"""Chapter 02: DQN from depth images with a 5 × 5 action grid, and the ultrasonic filter.

Study: Tu & Juang (2023), *UAV Path Planning and Obstacle Avoidance Based on Reinforcement
Learning in 3D Environments*, Actuators 12(2):57, §4.3–4.4, §5.2 (``shared/papers/002``).

What runs:

* **DQN** (Stable-Baselines3) on :class:`~navlab.envs.aero.AeroForestEnv` (depth image in, 25
  grid cells out). ``full`` = Table 4: 140 000 iterations (env steps), batch 32, γ = 0.95,
  learning rate 6·10⁻⁶, on the paper's 320 × 180 images; the run goes on to 200 000 steps so that
  the paper's "the loss diverges past 150 000 iterations" can be checked, and the agent kept is the
  one at 140 000 steps. ``quick`` = 36 × 64 images, 30 000 steps, learning rate 10⁻⁴ (at 6·10⁻⁶
  nothing is learnt in 30 000 steps; the trend needs the larger rate); ``smoke`` = a few hundred
  steps (numbers meaningless).
* **References** on the same fixed starts: random actions, straight flight (the centre cell),
  and a reactive rule (fly to the freest cell of the current image, ties to the smaller turn).
* **Scripted scenes** like Figs. 39–40: one tree straight ahead; two trees with a gap ahead.
* **Ultrasonic** (Table 1): the simulated HC-SR04 and the filter in both readings of "previous
  value", at the paper's distances 35–450 cm (the paper goes beyond the sensor's 400 cm spec).

The network: SB3's ``CnnPolicy`` with a small three-layer CNN (:class:`SmallDepthCNN`, 16-32-32
filters, 64 features) instead of NatureCNN, so that an agent file is ~0.5 MB rather than ~1.8 MB;
the paper's own network (Fig. 22, 227 × 227 × 3 input) is not specified further.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
import pandas as pd
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from navlab import claims as C
from navlab.budget import PerBudget, agent_set_tag, resolve_budget
from navlab.envs.aero import AeroForestEnv, AeroForestParams, World, load_map
from navlab.envs.aero.ultrasonic import HCSR04, UltrasonicFilter, measure
from navlab.experiments.base import Experiment, ExperimentResult
from navlab.papers import table as paper_table
from navlab.paths import data_path
from navlab.pretrained import (agent_name, find_pretrained, get_or_train, list_pretrained, load_pretrained,
                               save_pretrained)

CHAPTER = "ch02"
STUDY = "tu_juang_2023"
PAPER_DISTANCES_CM = (35, 60, 75, 100, 200, 250, 300, 350, 400, 450)  # Table 1


# ----------------------------------------------------------------------------------------------
# configuration
@dataclass(frozen=True)
class DQNConfig:
    """DQN settings per budget. ``full`` follows Table 4 (iterations = env steps)."""

    timesteps: PerBudget[int] = PerBudget(smoke=300, quick=30_000, full=200_000)
    keep_at: PerBudget[int] = PerBudget(smoke=300, quick=30_000, full=140_000)  # Table 4: 140 000
    learning_rate: PerBudget[float] = PerBudget(smoke=1e-4, quick=1e-4, full=6e-6)  # Table 4: 0.000006
    batch_size: int = 32  # Table 4
    gamma: float = 0.95  # Table 4
    buffer_size: PerBudget[int] = PerBudget(smoke=1_000, quick=30_000, full=50_000)
    learning_starts: PerBudget[int] = PerBudget(smoke=100, quick=1_000, full=1_000)
    train_freq: int = 4
    target_update_interval: PerBudget[int] = PerBudget(smoke=100, quick=1_000, full=1_000)
    exploration_fraction: float = 0.3
    exploration_final_eps: float = 0.05
    log_every: PerBudget[int] = PerBudget(smoke=100, quick=1_000, full=2_000)
    # full: 50 000 frames of 180 × 320 would take 5.8 GB with separate next-observations; SB3's
    # memory-optimised buffer halves that (it then treats the 300-step truncation as an episode end)
    optimize_memory: PerBudget[bool] = PerBudget(smoke=False, quick=False, full=True)
    image: PerBudget[tuple[int, int]] = PerBudget(smoke=(36, 64), quick=(36, 64), full=(180, 320))  # (H, W)


@dataclass(frozen=True)
class EvalConfig:
    n_starts: PerBudget[int] = PerBudget(smoke=4, quick=50, full=100)  # ≥ 50 fixed starts at quick
    scene_variants: PerBudget[int] = PerBudget(smoke=2, quick=8, full=16)
    ultrasonic_repeats: PerBudget[int] = PerBudget(smoke=2, quick=10, full=20)
    ultrasonic_readings: int = 40
    ultrasonic_warmup: int = 10


DQN_CONFIG = DQNConfig()
EVAL_CONFIG = EvalConfig()
EVAL_START_OFFSET = 0  # fixed evaluation starts 0..n-1 (forest seeds start_base + k)
VALIDATION_START_OFFSET = 10_000  # quality-floor starts, disjoint from the evaluation starts


STATES = ("depth", "rgb")
"""The DQN's state: the depth image (§4.2, §6; the chapter's) or the colour image (§4.3; a sensitivity)."""


def env_params_for(budget: str, observation: str = "depth") -> AeroForestParams:
    """The env a budget trains and evaluates on (only the image size differs; ``observation`` the state)."""
    if observation not in STATES:
        raise ValueError(f"observation must be one of {', '.join(STATES)}, got {observation!r}")
    h, w = DQN_CONFIG.image(budget)
    return AeroForestParams(width=w, height=h, observation=observation)


def make_env(budget: str = "quick", observation: str = "depth", **kwargs: Any) -> AeroForestEnv:
    return AeroForestEnv(env_params_for(budget, observation), **kwargs)


# ----------------------------------------------------------------------------------------------
# the network
class SmallDepthCNN(BaseFeaturesExtractor):
    """Three conv layers (16, 32, 32 filters; kernels 8/4/3 and strides 4/2/1 as in NatureCNN) and
    a linear layer to ``features_dim`` features. Input (1, H, W) uint8, scaled to [0, 1] by SB3."""

    def __init__(self, observation_space, features_dim: int = 64):
        super().__init__(observation_space, features_dim)
        n_in = observation_space.shape[0]
        self.cnn = nn.Sequential(
            nn.Conv2d(n_in, 16, 8, stride=4), nn.ReLU(),
            nn.Conv2d(16, 32, 4, stride=2), nn.ReLU(),
            nn.Conv2d(32, 32, 3, stride=1), nn.ReLU(), nn.Flatten())
        with torch.no_grad():
            n_flat = self.cnn(torch.as_tensor(observation_space.sample()[None]).float()).shape[1]
        self.linear = nn.Sequential(nn.Linear(n_flat, features_dim), nn.ReLU())

    def forward(self, obs):
        return self.linear(self.cnn(obs))


def build_model(env: Any, budget: str, seed: int, learning_rate: float | None = None):
    """An SB3 DQN with the budget's settings (one torch thread)."""
    import torch
    from stable_baselines3 import DQN

    torch.set_num_threads(1)
    c = DQN_CONFIG
    return DQN(
        "CnnPolicy", env,
        learning_rate=c.learning_rate(budget) if learning_rate is None else learning_rate,
        buffer_size=c.buffer_size(budget), learning_starts=c.learning_starts(budget),
        batch_size=c.batch_size, gamma=c.gamma, train_freq=c.train_freq,
        target_update_interval=c.target_update_interval(budget),
        exploration_fraction=c.exploration_fraction, exploration_final_eps=c.exploration_final_eps,
        optimize_memory_usage=c.optimize_memory(budget),
        replay_buffer_kwargs=dict(handle_timeout_termination=False) if c.optimize_memory(budget) else None,
        policy_kwargs=dict(features_extractor_class=SmallDepthCNN, features_extractor_kwargs=dict(features_dim=64)),
        seed=seed, device="cpu", verbose=0,
    )


# ----------------------------------------------------------------------------------------------
# the DQN loss (the notebook's exercise is checked against SB3 with these)
def replay_batch(model: Any, batch_size: int, seed: int = 0):
    """A fixed batch from the model's replay buffer (the same ``seed`` gives the same batch)."""
    import torch

    buf = model.replay_buffer
    n = buf.size()
    if n == 0:
        raise ValueError("the replay buffer is empty: collect some steps first (model.learn)")
    idx = np.random.default_rng(seed).integers(0, n, size=batch_size)
    state = torch.random.get_rng_state()
    try:
        return buf._get_samples(idx, env=model._vec_normalize_env)
    finally:
        torch.random.set_rng_state(state)


def td_loss(model: Any, batch: Any) -> tuple[float, float]:
    """SB3 DQN's loss on ``batch`` computed step by step (Algorithm 3, Eq. 3):

    ``y = r + γ·(1 − done)·max_a' Q_target(s', a')``, loss = Huber(Q(s, a) − y) (SB3 uses the
    smooth-L1 loss, i.e. Huber with δ = 1, where the paper writes the square error). Also returns
    the batch's mean ``max_a Q(s, a)`` (Fig. 34's quantity).
    """
    import torch
    import torch.nn.functional as F

    with torch.no_grad():
        next_q = model.q_net_target(batch.next_observations).max(dim=1).values.reshape(-1, 1)
        target = batch.rewards + (1 - batch.dones) * model.gamma * next_q
        q_all = model.q_net(batch.observations)
        q = torch.gather(q_all, 1, batch.actions.long())
        loss = F.smooth_l1_loss(q, target)
    return float(loss), float(q_all.max(dim=1).values.mean())


def sb3_loss_on_batch(model: Any, batch: Any) -> float:
    """The loss SB3's own ``DQN.train`` computes on ``batch`` (its gradient step is undone).

    SB3's replay buffer is made to return ``batch``, ``train(1 step)`` runs, and the logged
    ``train/loss`` is read; the weights and optimizer state are restored afterwards.
    """
    from stable_baselines3.common.logger import configure

    policy_state = copy.deepcopy(model.policy.state_dict())
    opt_state = copy.deepcopy(model.policy.optimizer.state_dict())
    n_updates = model._n_updates
    old_logger = getattr(model, "_logger", None)
    model.set_logger(configure(None, []))
    original = model.replay_buffer.sample
    model.replay_buffer.sample = lambda *a, **k: batch
    try:
        model.train(gradient_steps=1, batch_size=int(batch.observations.shape[0]))
        value = float(model.logger.name_to_value["train/loss"])
    finally:
        model.replay_buffer.sample = original
        model.policy.load_state_dict(policy_state)
        model.policy.optimizer.load_state_dict(opt_state)
        model._n_updates = n_updates
        if old_logger is not None:
            model.set_logger(old_logger)
    return value


def _history_callback(every: int, keep_at: int, desc: str, progress: bool, restore: bool = True):
    from stable_baselines3.common.callbacks import BaseCallback

    class History(BaseCallback):
        """Every ``every`` steps: the TD loss and mean max-Q on a fixed-seed replay batch of 256;
        at ``keep_at`` steps a copy of the weights (restored at the end of training)."""

        def __init__(self) -> None:
            super().__init__()
            self.history: list[tuple[int, float, float]] = []
            self.kept: dict | None = None

        def _on_training_start(self) -> None:
            from tqdm.auto import tqdm

            self.bar = tqdm(total=self.locals.get("total_timesteps", 0), desc=desc, disable=not progress, leave=False)

        def _on_step(self) -> bool:
            self.bar.update(1)
            t = self.num_timesteps
            if t % every == 0 and self.model.replay_buffer.size() > self.model.learning_starts:
                batch = replay_batch(self.model, 256, seed=t)
                loss, maxq = td_loss(self.model, batch)
                self.history.append((t, loss, maxq))
            if t == keep_at:
                self.kept = copy.deepcopy(self.model.policy.state_dict())
            return True

        def _on_training_end(self) -> None:
            self.bar.close()
            if self.kept is not None and restore:  # a chunked run restores them once, at its end
                self.model.policy.load_state_dict(self.kept)

    return History()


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
    """The greedy policy of an SB3 model. Sets torch to one thread (the kit's rule): on a shared
    2-core machine a second inference thread made each small forward pass ~30× slower."""
    torch.set_num_threads(1)
    return lambda obs, env: int(model.predict(obs, deterministic=True)[0])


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


def scene_env(scene: str, offset: float, budget: str) -> AeroForestEnv:
    return AeroForestEnv(replace(env_params_for(budget), max_steps=30), world=scene_world(scene, offset))


def fly_scene(policy: Policy, scene: str, offset: float, budget: str) -> Flight:
    """Fly 30 steps (30 m) from (0, 0) heading +x: success = no collision and past the trees (x > 14 m)."""
    env = scene_env(scene, offset, budget)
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


# ----------------------------------------------------------------------------------------------
# training and agents
def dqn_name(seed: int, budget: str | None = "quick", observation: str = "depth") -> str:
    """``dqn_seed0`` for the quick set (smoke and quick), ``dqn_full_seed0`` for the full set
    (:func:`navlab.budget.agent_set`): the full agents ship beside the quick ones; ``dqn_rgb_seed0`` for an
    agent on the RGB state."""
    return agent_name("dqn", "rgb" if observation == "rgb" else "", agent_set_tag(budget), f"seed{seed}")


def quality_floor(budget: str, observation: str = "depth") -> dict:
    """What every shipped agent must reach on validation starts (a regression floor, well above
    straight flight's ~20 m but far below the reactive rule). RGB-state agents at quick barely learn
    (29-68 m on the validation starts: the finding of the state sensitivity, docs/ch02.md), so theirs is
    15 m: it still fails an agent that crashes within the first metres."""
    floor = 0.0 if budget == "smoke" else (30.0 if observation == "depth" else 15.0)
    return {"metric": "mean_distance_m", "min": floor, "episodes": 10, "starts_from": VALIDATION_START_OFFSET}


CHECKPOINT_EVERY: PerBudget[int | None] = PerBudget(smoke=None, quick=None, full=20_000)
"""Timesteps per checkpointed chunk at full (``None``: one ``learn`` call). A full DQN (200 000 steps on
180 × 320 frames) runs for about an hour, so it writes its model, replay buffer and history every 20 000 steps
into :func:`train_run_dir` and resumes from there."""


def train_run_dir(seed: int, budget: str | None = None) -> Path:
    """``results/ch02/train/<agent name>/`` (git-ignored; ``$NAVLAB_CH02_RUNS`` moves the root)."""
    import os

    from navlab.paths import REPO_ROOT

    root = os.environ.get("NAVLAB_CH02_RUNS")
    return (Path(root) if root else REPO_ROOT / "results" / "ch02" / "train") / dqn_name(seed, budget)


def _finish(model: Any, budget: str, seed: int, seconds: float, history: Sequence, extra: dict | None = None,
            observation: str = "depth") -> tuple[Any, dict]:
    c = DQN_CONFIG
    floor = quality_floor(budget, observation)
    val = evaluate(model_policy(model), make_env(budget, observation),
                   range(floor["starts_from"], floor["starts_from"] + floor["episodes"]))
    out = {"train_seconds": seconds, "timesteps": c.timesteps(budget), "kept_at": c.keep_at(budget),
           "learning_rate": c.learning_rate(budget), "history": [list(h) for h in history],
           "validation_mean_distance_m": float(val["distance_m"].mean()),
           "quality_floor": floor}
    out.update(extra or {})
    return model, out


def train_agent(budget: str, seed: int, progress: bool = False, run_dir: str | Path | None = None,
                chunk: int | None = None, observation: str = "depth"):
    """Train one DQN; returns ``(model, extra)`` for the store.

    The weights kept are those at ``keep_at`` (Table 4's 140 000 at full; training goes on to 200 000 so the
    loss and Q curves show what comes after). Where :data:`CHECKPOINT_EVERY` sets a chunk (full; or ``chunk``
    / ``run_dir`` given) the run trains in chunks inside :func:`train_run_dir` and resumes from its last chunk;
    ε decays over the whole run (:class:`~navlab.agents.sb3.checkpoint.RunProgressSchedule`), so a chunked
    run is the run one ``learn`` call would make. ``observation="rgb"`` trains on the colour state (one call).
    """
    budget = resolve_budget(budget)
    chunk = chunk if chunk is not None else CHECKPOINT_EVERY(budget)
    if (chunk is None and run_dir is None) or observation != "depth":
        from navlab.seeding import seed_everything

        seed_everything(seed)
        env = make_env(budget, observation)
        env.reset(seed=seed)
        model = build_model(env, budget, seed)
        c = DQN_CONFIG
        cb = _history_callback(c.log_every(budget), c.keep_at(budget), f"DQN seed {seed}", progress)
        t0 = time.perf_counter()
        model.learn(total_timesteps=c.timesteps(budget), callback=cb)
        return _finish(model, budget, seed, time.perf_counter() - t0, cb.history, observation=observation)
    from navlab.agents.sb3.checkpoint import run_lock

    folder = Path(run_dir) if run_dir is not None else train_run_dir(seed, budget)
    with run_lock(folder, "wait for it, or set $NAVLAB_CH02_RUNS to another folder"):
        return _train_chunked(budget, seed, progress, folder, int(chunk or DQN_CONFIG.timesteps(budget)))


def _train_chunked(budget: str, seed: int, progress: bool, folder: Path, chunk: int) -> tuple[Any, dict]:
    import json

    import torch
    from stable_baselines3 import DQN

    from navlab.agents.sb3.checkpoint import RunProgressSchedule, end_chunk, load_checkpoint, read_run_state
    from navlab.fileio import atomic_save
    from navlab.seeding import seed_everything

    c = DQN_CONFIG
    total, keep_at = int(c.timesteps(budget)), int(c.keep_at(budget))
    kept_file = folder / "kept.pt"
    ident = {"seed": int(seed), "budget": budget, "env_params": env_params_for(budget).to_dict(),
             "timesteps": total, "keep_at": keep_at, "learning_rate": c.learning_rate(budget)}
    state = read_run_state(folder, ident)
    env = make_env(budget)
    if state is not None:
        done = int(state["steps_done"])
        model = load_checkpoint(DQN, folder, env, replay=done < total)
        seed_everything(seed + 7919 * (done // chunk + 1), env)
        state["resumed_at"].append(done)
    else:
        seed_everything(seed)
        env.reset(seed=seed)
        model = build_model(env, budget, seed)
        state = {**json.loads(json.dumps(ident)), "steps_done": 0, "history": [], "wall_s": 0.0, "resumed_at": [],
                 "chunk_wall": []}
    base_schedule = model.exploration_schedule
    if isinstance(base_schedule, RunProgressSchedule):  # a resumed run saved the last chunk's wrapper
        base_schedule = base_schedule.schedule
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=total, initial=int(state["steps_done"]), desc=f"DQN seed {seed}", leave=False)
    while state["steps_done"] < total:
        done = int(state["steps_done"])
        n = min(chunk, total - done)
        model.exploration_schedule = RunProgressSchedule(base_schedule, done, n, total)
        cb = _history_callback(c.log_every(budget), keep_at, f"DQN seed {seed}", False, restore=False)
        t0 = time.perf_counter()
        model.learn(total_timesteps=n, callback=cb, reset_num_timesteps=(done == 0))
        state["wall_s"] = round(state["wall_s"] + time.perf_counter() - t0, 1)
        state["steps_done"] = int(model.num_timesteps)
        state["history"] += [list(h) for h in cb.history]
        state["chunk_wall"].append([state["steps_done"], state["wall_s"]])
        if cb.kept is not None:
            atomic_save(lambda name: torch.save(cb.kept, name), kept_file, ".pt")
        end_chunk(model, folder, state, last=state["steps_done"] >= total)
        if bar is not None:
            bar.update(n)
    if bar is not None:
        bar.close()
    model.exploration_schedule = base_schedule
    if kept_file.exists():
        model.policy.load_state_dict(torch.load(kept_file))
    return _finish(model, budget, seed, state["wall_s"], state["history"],
                   {"resumed_at": list(state["resumed_at"]), "checkpoint_every": chunk})


def train(budget: str | None = None, seeds: Sequence[int] | None = None, progress: bool = True,
          command: str | None = None, ship: bool = False, force: bool = False,
          observation: str = "depth") -> list[Path]:
    """``navlab train ch02``: one DQN per seed, saved through the pretrained store (``observation="rgb"``: the
    RGB-state agents of the state sensitivity, ``dqn_rgb_seed<N>``)."""
    budget = resolve_budget(budget)
    seeds = list(default_seeds(budget) if seeds is None else seeds)
    paths = []
    for seed in seeds:
        model, extra = train_agent(budget, seed, progress, observation=observation)
        rgb = f" --set observation={observation}" if observation != "depth" else ""
        cmd = command or f"navlab train ch02 --budget {budget} --seed {seed}{rgb}{' --ship' if ship else ''}"
        paths.append(save_pretrained(model, CHAPTER, dqn_name(seed, budget, observation), command=cmd, seed=seed,
                                     budget=budget, env_params=env_params_for(budget, observation).to_dict(),
                                     extra=extra, ship=ship, force=force))
    return paths


def get_agents(budget: str, seeds: Sequence[int], progress: bool = True,
               observation: str = "depth") -> dict[int, tuple[Any, Any]]:
    """seed → (model, record): the stored agent when one matches, else trained now (and saved in
    the user folder)."""
    out = {}
    params = env_params_for(budget, observation).to_dict()
    for seed in seeds:
        out[seed] = get_or_train(
            CHAPTER, dqn_name(seed, budget, observation), env_params=params,
            train_fn=lambda s=seed: train_agent(budget, s, progress, observation=observation),
            budget=budget, seed=seed, command=f"navlab train ch02 --budget {budget} --seed {seed}",
            env=make_env(budget, observation))
    return out


def state_comparison(budget: str, seeds: Sequence[int], progress: bool = False) -> pd.DataFrame:
    """The state sensitivity (§4.3 vs §4.2/§6): DQN on the depth state and on the RGB state, each seed's agent
    flown from the same fixed evaluation starts; one row per state and seed: mean distance (m), collision-free
    flights / flights. Rewards come from the depth image in both (only the network's input differs)."""
    starts = range(EVAL_START_OFFSET, EVAL_START_OFFSET + EVAL_CONFIG.n_starts(budget))
    rows = []
    for observation in STATES:
        agents = get_agents(budget, seeds, progress, observation=observation)
        env = make_env(budget, observation)
        for seed in seeds:
            ev = evaluate(model_policy(agents[seed][0]), env, starts, progress, f"DQN {observation} {seed}")
            rows.append({"state": observation, "seed": seed, "mean_distance_m": float(ev["distance_m"].mean()),
                         "collision_free": int(ev["collision_free"].sum()), "flights": len(ev),
                         "source": agents[seed][1].source})
    return pd.DataFrame(rows)


def default_seeds(budget: str) -> list[int]:
    return [0] if resolve_budget(budget) == "smoke" else [0, 1, 2]


# ----------------------------------------------------------------------------------------------
# the experiment
def history_frame(agents: dict[int, tuple[Any, Any]]) -> pd.DataFrame:
    rows = []
    for seed, (_m, rec) in agents.items():
        for t, loss, maxq in rec.extra.get("history", []):
            rows.append({"seed": seed, "timestep": int(t), "loss": float(loss), "max_q": float(maxq)})
    return pd.DataFrame(rows, columns=["seed", "timestep", "loss", "max_q"])


def evaluation_frame(agents: dict[int, tuple[Any, Any]], budget: str, seeds: Sequence[int],
                     progress: bool = False) -> pd.DataFrame:
    """Every policy on the same fixed starts; DQN and random once per seed, straight and reactive
    (deterministic) once, repeated for each seed so that every method has one value per seed."""
    env = make_env(budget)
    starts = range(EVAL_START_OFFSET, EVAL_START_OFFSET + EVAL_CONFIG.n_starts(budget))
    frames = []
    det = {"straight": evaluate(straight_policy, env, starts, progress, "straight"),
           "reactive": evaluate(reactive_policy, env, starts, progress, "reactive")}
    for seed in seeds:
        for name, df in det.items():
            frames.append(df.assign(policy=name, seed=seed))
        frames.append(evaluate(random_policy(seed), env, starts, progress, f"random {seed}").assign(policy="random", seed=seed))
        model = agents[seed][0]
        frames.append(evaluate(model_policy(model), env, starts, progress, f"DQN {seed}").assign(policy="dqn", seed=seed))
    return pd.concat(frames, ignore_index=True)


def scene_frame(agents: dict[int, tuple[Any, Any]], budget: str, seeds: Sequence[int]) -> pd.DataFrame:
    rows = []
    offsets = scene_offsets(EVAL_CONFIG.scene_variants(budget))
    policies: dict[str, Policy] = {"straight": straight_policy, "reactive": reactive_policy}
    for scene in ("one_tree", "two_trees"):
        for off in offsets:
            for name, pol in policies.items():
                f = fly_scene(pol, scene, float(off), budget)
                for seed in seeds:
                    rows.append({"scene": scene, "offset_m": float(off), "policy": name, "seed": seed,
                                 "success": scene_success(f), "collided": f.collided})
            for seed in seeds:
                f = fly_scene(model_policy(agents[seed][0]), scene, float(off), budget)
                rows.append({"scene": scene, "offset_m": float(off), "policy": "dqn", "seed": seed,
                             "success": scene_success(f), "collided": f.collided})
    return pd.DataFrame(rows)


def summary_frame(ev: pd.DataFrame) -> pd.DataFrame:
    """Per policy: mean distance over seeds (± std of the per-seed means) and collision-free flights
    pooled over seeds with a Wilson 95 % interval."""
    rows = []
    for pol, g in ev.groupby("policy", sort=False):
        per_seed = g.groupby("seed")["distance_m"].mean()
        k, n = int(g["collision_free"].sum()), len(g)
        lo, hi = C.wilson_interval(k, n)
        rows.append({"policy": pol, "mean_distance_m": per_seed.mean(), "std_over_seeds": per_seed.std(ddof=0),
                     "mean_reach_m": g["reach_m"].mean(),
                     "collision_free": k, "flights": n, "collision_free_rate": k / n, "wilson_lo": lo, "wilson_hi": hi})
    return pd.DataFrame(rows)


def _per_seed(ev: pd.DataFrame, policy: str, col: str = "distance_m") -> list[float]:
    return ev[ev["policy"] == policy].groupby("seed")[col].mean().tolist()


def _window_means(hist: pd.DataFrame, col: str, lo: float, hi: float) -> list[float]:
    w = hist[(hist["timestep"] > lo) & (hist["timestep"] <= hi)]
    return w.groupby("seed")[col].mean().tolist()


def _max_q_reason(budget: str) -> str:
    p = env_params_for(budget)
    g = DQN_CONFIG.gamma
    return (f"every step's reward is the free share of the chosen cell, in [0, 1] ({p.collision_penalty:g} only on the "
            f"collision that ends an episode), so Q bootstraps from about 0 towards positive values up to "
            f"r/(1 − γ) = 1/(1 − {g:g}) = {1 / (1 - g):g}: the maximum Q-value rises for any learner, good or bad, "
            "and says nothing about avoiding trees")


def reading_time_bound(distance_cm: float | None = None, pings: int = 5) -> float:
    """The simulated duration of one filtered reading at ``distance_cm`` (default: Table 1's farthest, 450 cm):
    ``pings`` × (echo time + trigger + settle) of :class:`~navlab.envs.aero.ultrasonic.HCSR04`'s defaults.
    The duration has no noise, so this is what every reading at that distance costs."""
    s = HCSR04()
    d = max(PAPER_DISTANCES_CM) if distance_cm is None else distance_cm
    return pings * (s.echo_time_us(d) * 1e-6 + s.trigger_s + s.settle_s)


def _scaled_loss(hist: pd.DataFrame, lo: float, hi: float) -> list[float]:
    """Per seed: the window's mean loss over the square of its mean max Q (NaN where max Q is 0)."""
    w = hist[(hist["timestep"] > lo) & (hist["timestep"] <= hi)]
    g = w.groupby("seed")
    q2 = g["max_q"].mean() ** 2
    return (g["loss"].mean() / q2.where(q2 > 0)).tolist()


def loss_diverges(hist: pd.DataFrame, before: tuple[float, float] = (100_000, 150_000),
                  after: tuple[float, float] = (150_000, 200_000)) -> C.Decision:
    """Does the TD loss diverge between the ``before`` and ``after`` windows (Fig. 33), beyond Q's own growth?

    The TD error scales with Q: if every Q-value grows by a factor c, the square error grows by c² and SB3's
    Huber loss by between c and c². A loss that grows only because Q's scale grows is not a divergence, so the
    rule asks for two things at once (:func:`navlab.claims.agree`): the raw loss rises beyond the spread over
    seeds, **and** the loss over (mean max Q)² (the largest a pure Q-scale growth can make the loss grow) rises
    beyond the spread over seeds. ``yes`` (``no``) only when both rise (both fall). For the Huber loss in its
    linear range the scaled loss falls under a pure scale growth, so the rule is conservative: it can miss a
    divergence in which Q explodes with the loss, but it never calls a scale growth a divergence.
    """
    raw = C.greater(_window_means(hist, "loss", *after), _window_means(hist, "loss", *before),
                    names=("loss after", "loss before"), fmt="{:.4g}")
    scaled = C.greater(_scaled_loss(hist, *after), _scaled_loss(hist, *before),
                       names=("loss/(max Q)² after", "loss/(max Q)² before"), fmt="{:.3g}")
    return C.agree({"raw loss rises": raw, "loss / (max Q)² rises": scaled},
                   rule=f"the mean loss over {after[0]:g}–{after[1]:g} steps above {before[0]:g}–{before[1]:g} "
                        "beyond the spread over seeds, AND the same for the loss over (mean max Q)², so that a loss "
                        "growing only with the Q scale is not a divergence")


def make_claims(budget: str, ev: pd.DataFrame, hist: pd.DataFrame, scenes: pd.DataFrame,
                us: pd.DataFrame) -> pd.DataFrame:
    rows = []
    dqn = ev[ev["policy"] == "dqn"]
    for ref in ("random", "straight", "reactive"):
        r = ev[ev["policy"] == ref]
        dist = C.greater(_per_seed(ev, "dqn"), _per_seed(ev, ref), names=("DQN", ref), fmt="{:.1f}")
        rate = C.rate_greater(int(dqn["collision_free"].sum()), len(dqn), int(r["collision_free"].sum()), len(r),
                              names=("DQN", ref))
        d = C.combine([dist, rate], what="measures (distance, collision-free 300-step flights)")
        rows.append(C.claim(
            f"the trained DQN avoids trees better than {ref} flight",
            "the drone avoids the trees after training (§5.2, Figs. 39–40); no numbers",
            f"distance before a collision: DQN {C.fmt_spread(_per_seed(ev, 'dqn'), '{:.1f}')} m vs "
            f"{ref} {C.fmt_spread(_per_seed(ev, ref), '{:.1f}')} m; collision-free: DQN "
            f"{C.fmt_rate(int(dqn['collision_free'].sum()), len(dqn))}, {ref} "
            f"{C.fmt_rate(int(r['collision_free'].sum()), len(r))}",
            d))
    # max Q rises (Fig. 34)
    if hist.empty:
        dq = C.undetermined("rule: max Q over the last fifth of training above the first fifth beyond the "
                            "spread over seeds; no training history recorded")
        ours = "no history"
    else:
        t_max = hist["timestep"].max()
        t_min = hist["timestep"].min()
        span = t_max - t_min
        early = _window_means(hist, "max_q", t_min - 1, t_min + 0.2 * span)
        late = _window_means(hist, "max_q", t_max - 0.2 * span, t_max)
        measured = C.greater(late, early, names=("max Q, last fifth", "max Q, first fifth"))
        ours = f"max Q first fifth {C.fmt_spread(early)}, last fifth {C.fmt_spread(late)}"
        dq = C.by_construction(_max_q_reason(budget),
                               measured=f"{measured.holds} ({measured.evidence.split('; ', 1)[-1]})")
    rows.append(C.claim("the maximum Q-value rises during training (holds by construction with these rewards, not a "
                        "sign of learning)", "Fig. 34: max Q rises over the iterations", ours, dq))
    # the loss diverges past 150 000 iterations (Fig. 33)
    if hist.empty or hist["timestep"].max() < 190_000:
        dl = C.undetermined("rule: mean loss over 150k–200k steps above 100k–150k beyond the spread over "
                            "seeds; needs training past 150 000 steps (the full budget trains 200 000), this "
                            f"run ({budget}) trained {0 if hist.empty else int(hist['timestep'].max())}")
        ours = "not trained that far"
    else:
        dl = loss_diverges(hist)
        before = _window_means(hist, "loss", 100_000, 150_000)
        after = _window_means(hist, "loss", 150_000, 200_000)
        nb, na = _scaled_loss(hist, 100_000, 150_000), _scaled_loss(hist, 150_000, 200_000)
        ours = (f"loss 100k–150k {C.fmt_spread(before, '{:.4f}')}, 150k–200k {C.fmt_spread(after, '{:.4f}')}; "
                f"loss / (max Q)² {C.fmt_spread(nb, '{:.3g}')} → {C.fmt_spread(na, '{:.3g}')}")
    rows.append(C.claim("the loss diverges past 150 000 iterations", "§5.2, Fig. 33", ours, dl))
    # scripted scenes
    for scene, text in (("one_tree", "dodges one tree straight ahead (Fig. 39)"),
                        ("two_trees", "passes between two trees (Fig. 40)")):
        s = scenes[(scenes["scene"] == scene) & (scenes["policy"] == "dqn")]
        k, n = int(s["success"].sum()), len(s)
        st = scenes[(scenes["scene"] == scene) & (scenes["policy"] == "straight")]
        ks, ns = int(st["success"].sum()), len(st)
        kc = int((~s["collided"].astype(bool)).sum())
        rows.append(C.claim(
            f"the DQN {text}", "one flight shown: the drone passes the obstacle and flies on",
            f"past the trees without a collision: DQN {C.fmt_rate(k, n)} of scripted flights (offsets × seeds), "
            f"straight {C.fmt_rate(ks, ns)}; DQN flights without a collision (passed or not): {C.fmt_rate(kc, n)}",
            C.rate_at_least(k, n, 0.5, name="DQN scene success")))
    # Table 1
    paper = paper_table(STUDY, "table1")
    for ref in ("output", "median"):
        u = us[us["reference"] == ref]
        per = {f"{d} cm": C.below(u[u["dist_real_cm"] == d]["error_pct"].tolist(), 1.5, name=f"error % at {d} cm")
               for d in PAPER_DISTANCES_CM}
        de = C.every(per, what="distances")
        worst = u.groupby("dist_real_cm")["error_pct"].mean()
        rows.append(C.claim(
            f"the filtered HC-SR04 error stays below 1.5 % (previous value = previous {ref})",
            f"Table 1: errors {paper['error_pct'].min():.2f}–{paper['error_pct'].max():.2f} % at 35–450 cm "
            "(450 cm is beyond the 400 cm spec)",
            f"mean error per distance {worst.min():.2f}–{worst.max():.2f} % (worst at {int(worst.idxmax())} cm); "
            f"within the 400 cm spec at most {worst[worst.index <= 400].max():.2f} %",
            de))
    ut = us[us["reference"] == "output"]
    bound = reading_time_bound()
    measured_max = float(ut["cost_time_s"].max())
    rows.append(C.claim(
        "a filtered reading costs less than 0.2 s (true by construction of the simulated sensor)",
        f"Table 1: {paper['cost_time_s'].min():.4f}–{paper['cost_time_s'].max():.4f} s",
        f"simulated acquisition {ut['cost_time_s'].min():.4f}–{measured_max:.4f} s per reading "
        f"(5 pings); our filter's compute {ut['cpu_time_s'].mean() * 1e6:.0f} µs",
        C.by_construction(f"a simulated reading lasts 5 pings × (echo time + trigger + {HCSR04().settle_s * 1e3:g} ms "
                          f"settle), at most {bound:.4f} s at Table 1's farthest {max(PAPER_DISTANCES_CM)} cm, below "
                          "0.2 s whatever the filter does", check=bound < 0.2 and measured_max <= bound + 1e-9,
                          measured=f"{measured_max:.4f} s at most")))
    return C.claims_table(rows)


def run(budget: str | None = None, seeds: Sequence[int] | None = None, progress: bool = True) -> ExperimentResult:
    """Agents (stored or trained), evaluation on fixed starts, scenes, Table 1, claims, figures."""
    from navlab.plotting import ch02 as P

    torch.set_num_threads(1)
    budget = resolve_budget(budget)
    seeds = list(default_seeds(budget) if seeds is None else seeds)
    agents = get_agents(budget, seeds, progress)
    hist = history_frame(agents)
    ev = evaluation_frame(agents, budget, seeds, progress)
    summary = summary_frame(ev)
    scenes = scene_frame(agents, budget, seeds)
    us_raw = ultrasonic_table(EVAL_CONFIG.ultrasonic_repeats(budget), EVAL_CONFIG.ultrasonic_readings,
                              EVAL_CONFIG.ultrasonic_warmup)
    us = ultrasonic_summary(us_raw)
    claims = make_claims(budget, ev, hist, scenes, us_raw)
    env = make_env(budget)
    flights = {name: fly(pol, env, 0) for name, pol in
               (("random", random_policy(seeds[0])), ("straight", straight_policy), ("reactive", reactive_policy),
                ("dqn", model_policy(agents[seeds[0]][0])))}
    env.reset(options={"start": 0})
    figures = {
        "training_curves": P.training_curves(hist),
        "depth_grid": P.depth_with_grid(env.depth, env.cell_rewards(), env.params),
        "trajectories": P.trajectories(env.world, flights),
        "table1": P.table1_side_by_side(us),
        "distance_by_policy": P.distance_by_policy(ev),
    }
    tables = {"evaluation": ev, "summary": summary, "scenes": scenes, "history": hist,
              "ultrasonic_raw": us_raw, "ultrasonic": us}
    return ExperimentResult(CHAPTER, budget, seeds, tables=tables, figures=figures, claims=claims,
                            extra={"agents": agents, "flights": flights})


def agent_quality(record: Any, episodes: int) -> float:
    """The quality-floor metric of a stored agent: mean distance (m) over ``episodes`` validation
    starts (disjoint from the evaluation starts), on the env of the agent's budget."""
    from navlab.pretrained import load_record_model

    budget = record.budget
    observation = record.env_params.get("observation", "depth")
    model = load_record_model(record, env_params_for(budget, observation).to_dict())
    start = int(record.extra.get("quality_floor", {}).get("starts_from", VALIDATION_START_OFFSET))
    ev = evaluate(model_policy(model), make_env(budget, observation), range(start, start + int(episodes)))
    return float(ev["distance_m"].mean())


def _train_cli(budget: str, seeds: Sequence[int], progress: bool, command: str, ship: bool = False,
               force: bool = False, options: dict[str, str] | None = None) -> list[Path]:
    """``navlab train ch02 [--set observation=rgb]``: the chapter's depth agents, or the RGB-state ones."""
    opts = dict(options or {})
    observation = opts.pop("observation", "depth")
    if opts:
        raise ValueError(f"unknown ch02 training option(s) {sorted(opts)}; ch02 takes observation=depth|rgb")
    if observation not in STATES:
        raise ValueError(f"observation must be one of {', '.join(STATES)}, got {observation!r}")
    # the RGB agents' records get train()'s one-seed command each (navlab train ch02 ... --set observation=rgb)
    return train(budget, seeds, progress, command if observation == "depth" else None, ship=ship, force=force,
                 observation=observation)


EXPERIMENT = Experiment(
    name=CHAPTER,
    title="DQN from depth images (5 × 5 action grid) vs references; HC-SR04 median filter (Tu & Juang 2023 §4)",
    study=STUDY,
    run=run,
    default_seeds=default_seeds,
    train=_train_cli,
    key_figures=("training_curves", "trajectories", "table1"),
    agent_quality=agent_quality,
)

