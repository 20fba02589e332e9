"""Chapter 06: SaferSAC (study 000) against SAC and TD3 in the 2.5D world; ablations and the θ_obs sweep.

Pipeline, top to bottom:

1. :data:`AGENTS` names every agent the paper compares: SaferSAC (depth-semantic perception + FPER +
   AASP/ray mapping, θ_obs = 8 m), SB3 ``SAC`` and ``TD3`` (uniform replay, the fixed action box, the same
   perception and curriculum), the three ablations (w/o SI: U-depth detector; w/o FPER: standard PER;
   w/o AASP) and SaferSAC at θ_obs ∈ {5, 6, 7, 9, 10} m (θ_obs sets both AASP's threshold and the obstacle
   buffer's).
2. :func:`train_agent` runs the curriculum elementary → intermediate → advanced (:data:`CONFIG` per
   budget; at full 120k + 50k + 50k steps), each stage opening with ``random_steps`` uniform actions and no
   updates (the paper's 10k), Adam, lr 3e-4, γ 0.99; it records the actor loss after every update and stores
   its smoothness statistic plus a binned curve (:func:`compact_history`, at most 400 rows per history).
3. :func:`evaluate` flies fixed tasks (``reset(seed=EVAL_SEED + k)``: the same goals and start yaws for
   every agent) on the validation maps and returns one row per episode; :func:`summarise` gives ACR, SR, CR,
   NT and SPL (``navlab.metrics.spl``) per agent and map.
4. :func:`run` builds Tables 1-3 beside the paper's; Table 2 and 3 go through the sweep engine
   (:data:`SWEEP`, ``navlab sweep ch06``); :func:`claims` judges the paper's findings with
   :mod:`navlab.claims`.
5. :func:`train` (``navlab train ch06``) writes every agent through :mod:`navlab.pretrained`; with ``--ship`` it
   ships a matching user-trained agent instead of training again (:func:`ship_user_agent`).

``quick`` shrinks the maps to 0.4 of the paper's size at the same obstacle density (106 m square, goals on
the boundary of ±48 m) and trains 4k + 1.5k + 1.5k steps: enough to run everything on a laptop, far from the
paper's 220k.
"""

from __future__ import annotations

import math
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import pandas as pd

from navlab import claims as C
from navlab.agents.safersac.algorithm import AASPConfig, SaferSAC
from navlab.agents.safersac.extractor import ObstacleSetExtractor
from navlab.agents.safersac.fper import FPERReplayBuffer, PERReplayBuffer
from navlab.agents.safersac.observation import ObsLayout, SaferSACObservation
from navlab.agents.sb3.callbacks import EpisodeRecorder, LossRecorder
from navlab.budget import PerBudget, agent_set_tag, resolve_budget
from navlab.envs.aero.ch06 import CURRICULUM, VALIDATION, Ch06Params, SaferSACNavEnv, lidar_paper_angles
from navlab.experiments.base import Experiment, ExperimentResult
from navlab.metrics import spl
from navlab.pretrained import agent_name, find_pretrained, get_or_train, save_pretrained
from navlab.sweep import Sweep, SweepRun, load_results, run_sweep

STUDY = "safersac"
CHAPTER = "ch06"
EVAL_SEED = 60_000
MAP_LABELS = {"map1": "Map 1", "map2": "Map 2", "map3": "Map 3"}
THETAS = (5.0, 6.0, 7.0, 8.0, 9.0, 10.0)


@dataclass(frozen=True)
class AgentSpec:
    """One compared agent: its algorithm and which SaferSAC components it has."""

    label: str
    algorithm: str  # "safersac", "sac", "td3"
    detector: str = "semantic"  # "semantic" | "udepth" (w/o SI)
    buffer: str = "fper"  # "fper" | "per" | "uniform"
    aasp: bool = True
    theta_obs: float = 8.0

    @property
    def action_box(self) -> str:
        return "envelope" if self.aasp else "base"


AGENTS: dict[str, AgentSpec] = {
    "safersac": AgentSpec("SaferSAC", "safersac"),
    "sac": AgentSpec("SAC", "sac", buffer="uniform", aasp=False),
    "td3": AgentSpec("TD3", "td3", buffer="uniform", aasp=False),
    "safersac_wo_si": AgentSpec("SaferSAC w/o SI", "safersac", detector="udepth"),
    "safersac_wo_fper": AgentSpec("SaferSAC w/o FPER", "safersac", buffer="per"),
    "safersac_wo_aasp": AgentSpec("SaferSAC w/o AASP", "safersac", aasp=False),
    **{f"safersac_theta{int(t)}": AgentSpec(f"SaferSAC θ_obs={int(t)} m", "safersac", theta_obs=t)
       for t in THETAS if t != 8.0},
}
TABLE1_AGENTS = ("safersac", "sac", "td3")
TABLE2_AGENTS = ("safersac", "safersac_wo_si", "safersac_wo_fper", "safersac_wo_aasp")
TABLE3_AGENTS = tuple("safersac" if t == 8.0 else f"safersac_theta{int(t)}" for t in THETAS)


@dataclass(frozen=True)
class Ch06Config:
    """Sizes per budget. SB3 defaults otherwise (lr 3e-4, γ 0.99, τ 0.005, train_freq 1, Adam)."""

    scale: float
    max_steps: int
    stage_steps: tuple[int, int, int]
    random_steps: int
    buffer_size: int
    batch_size: int
    net_arch: tuple[int, ...]
    eval_episodes: int
    learning_rate: float = 3e-4
    gamma: float = 0.99

    def as_dict(self) -> dict[str, Any]:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}


CONFIG: PerBudget[Ch06Config] = PerBudget(
    smoke=Ch06Config(scale=0.4, max_steps=150, stage_steps=(150, 50, 50), random_steps=50, buffer_size=4000,
                     batch_size=32, net_arch=(32, 32), eval_episodes=1),
    quick=Ch06Config(scale=0.4, max_steps=150, stage_steps=(4000, 1500, 1500), random_steps=500,
                     buffer_size=30_000, batch_size=128, net_arch=(64, 64), eval_episodes=10),
    full=Ch06Config(scale=1.0, max_steps=400, stage_steps=(120_000, 50_000, 50_000), random_steps=10_000,
                    buffer_size=200_000, batch_size=256, net_arch=(256, 256), eval_episodes=200),
)


def default_seeds(budget: str) -> list[int]:
    """Seeds of ``navlab run/train ch06``: 0 at smoke; 0-2 at quick and full (Table 1 on three seeds; Tables 2-3 on
    :func:`ablation_seeds`)."""
    return {"smoke": [0], "quick": [0, 1, 2], "full": [0, 1, 2]}[resolve_budget(budget)]


# ---------------------------------------------------------------------------------------------- envs
def env_params_for(spec: AgentSpec, cfg: Ch06Config, level: str = "map2") -> Ch06Params:
    return Ch06Params(level=level, scale=cfg.scale, max_steps=cfg.max_steps, action_box=spec.action_box)


def make_env(spec: AgentSpec, cfg: Ch06Config, level: str) -> SaferSACObservation:
    """The agent's view of ``level``: the raw env wrapped by SaferSAC's perception (semantic or U-depth)."""
    return SaferSACObservation(SaferSACNavEnv(env_params_for(spec, cfg, level)), detector=spec.detector)


def recorded_env_params(spec: AgentSpec, cfg: Ch06Config) -> dict[str, Any]:
    """What a pretrained record checks: the task (all levels share it but the layout), perception, layout."""
    task = env_params_for(spec, cfg).as_dict()
    task.pop("level")
    import json

    return json.loads(json.dumps({"task": task, "curriculum": list(CURRICULUM), "detector": spec.detector,
                                  "layout": asdict(ObsLayout())}))


def aasp_config(spec: AgentSpec, params: Ch06Params) -> AASPConfig:
    layout = ObsLayout()
    a, b = layout.lidar_slice
    return AASPConfig(lidar_start=a, lidar_stop=b, lidar_range=params.lidar_range,
                      lidar_angles=tuple(float(x) for x in lidar_paper_angles(params.lidar_sectors)), dt=params.dt,
                      theta_obs=spec.theta_obs, v_base=params.v_base, omega_base=params.omega_base,
                      vz_max=params.vz_max)


# ---------------------------------------------------------------------------------------------- agents
def build_model(spec: AgentSpec, env: Any, cfg: Ch06Config, seed: int) -> Any:
    """The SB3 model of ``spec`` (SaferSAC subclass, or stock SAC / TD3)."""
    from stable_baselines3 import SAC, TD3
    from stable_baselines3.common.noise import NormalActionNoise

    common = dict(learning_rate=cfg.learning_rate, gamma=cfg.gamma, buffer_size=cfg.buffer_size,
                  batch_size=cfg.batch_size, learning_starts=cfg.random_steps, seed=seed, device="cpu", verbose=0,
                  policy_kwargs=dict(features_extractor_class=ObstacleSetExtractor, net_arch=list(cfg.net_arch)))
    if spec.algorithm == "sac":
        return SAC("MlpPolicy", env, **common)
    if spec.algorithm == "td3":
        return TD3("MlpPolicy", env, action_noise=NormalActionNoise(np.zeros(3), 0.1 * np.ones(3)), **common)
    params = env.unwrapped.params
    buffer_cls = {"fper": FPERReplayBuffer, "per": PERReplayBuffer}[spec.buffer]
    kwargs = {"theta_obs": spec.theta_obs, "theta_prec": 10.0} if spec.buffer == "fper" else {}
    return SaferSAC("MlpPolicy", env, aasp=aasp_config(spec, params) if spec.aasp else None,
                    replay_buffer_class=buffer_cls, replay_buffer_kwargs=kwargs, **common)


CHECKPOINT_EVERY = PerBudget(smoke=None, quick=None, full=10_000)
"""Timesteps per checkpointed chunk (``None``: each curriculum stage in one ``learn`` call, no checkpoint).

At full an agent trains for hours (≈ 25 SaferSAC steps/s on a loaded core), so it runs in chunks of 10 000
steps (≈ 7 min) and writes its model, replay buffer and histories after each (:func:`train_run_dir`)."""


def train_run_dir(name: str, seed: int, budget: str | None = None) -> Path:
    """``results/ch06/train/<agent file name>/`` (git-ignored; ``$NAVLAB_CH06_RUNS`` moves the root): the
    checkpoints of a chunked training run (:data:`CHECKPOINT_EVERY`)."""
    import os

    from navlab.paths import REPO_ROOT

    root = os.environ.get("NAVLAB_CH06_RUNS")
    return (Path(root) if root else REPO_ROOT / "results" / "ch06" / "train") / file_name(name, seed, budget)


def _stage_of(step: int, stage_steps: Sequence[int]) -> int:
    """Index of the curriculum stage that timestep ``step`` (steps done so far) falls in."""
    edges = np.cumsum(stage_steps)
    return int(min(np.searchsorted(edges, step, side="right"), len(stage_steps) - 1))


def train_agent(name: str, seed: int, budget: str | None = None, progress: bool = False,
                run_dir: str | Path | None = None, chunk: int | None = None) -> tuple[Any, dict]:
    """Train agent ``name`` through the curriculum; returns ``(model, extra)`` (histories, timing).

    Each stage opens with ``random_steps`` uniform actions and no updates. Where :data:`CHECKPOINT_EVERY` sets
    a chunk (full; or ``chunk`` / ``run_dir`` are given) the run is resumable: it trains in chunks inside
    :func:`train_run_dir` (or ``run_dir``) and after each writes ``latest.zip``, ``latest_replay.pkl`` and
    ``state.json`` (steps done, stage starts, the full loss and episode histories); a call that finds them
    continues from the last chunk. A resumed run is not bit-identical to an uninterrupted one (the episode in
    progress is cut, the perception tracker and the random generators restart from a seed derived from the
    steps done); ``extra["resumed_at"]`` lists where. SaferSAC's β annealing follows the stage
    (``SaferSAC.beta_span``), not the chunk.
    """
    import torch

    torch.set_num_threads(1)
    budget = resolve_budget(budget)
    cfg = CONFIG(budget)
    chunk = chunk if chunk is not None else CHECKPOINT_EVERY(budget)
    if chunk is None and run_dir is None:
        return _train_in_one_go(name, seed, budget, progress)
    from navlab.agents.sb3.checkpoint import run_lock

    folder = Path(run_dir) if run_dir is not None else train_run_dir(name, seed, budget)
    with run_lock(folder, "wait for it, or set $NAVLAB_CH06_RUNS to another folder"):
        return _train_chunked(name, seed, budget, progress, folder, int(chunk or max(cfg.stage_steps)))


def _train_in_one_go(name: str, seed: int, budget: str, progress: bool) -> tuple[Any, dict]:
    from navlab.seeding import seed_everything

    spec, cfg = AGENTS[name], CONFIG(budget)
    seed_everything(seed)
    env = make_env(spec, cfg, CURRICULUM[0])
    model = build_model(spec, env, cfg, seed)
    losses, episodes = LossRecorder(), EpisodeRecorder()
    stage_start: list[int] = []
    t0 = time.perf_counter()
    for i, level in enumerate(CURRICULUM):
        if i > 0:
            model.set_env(make_env(spec, cfg, level))
            model.learning_starts = model.num_timesteps + cfg.random_steps  # random actions, no updates
        stage_start.append(int(model.num_timesteps))
        model.learn(cfg.stage_steps[i], callback=[losses, episodes], reset_num_timesteps=(i == 0),
                    progress_bar=progress)
    seconds = time.perf_counter() - t0
    extra = _train_extra(name, cfg, seconds, stage_start, losses.history, episodes.episodes)
    if isinstance(model.replay_buffer, FPERReplayBuffer):
        extra["buffer_sizes"] = model.replay_buffer.buffer_sizes()
    return model, compact_history(extra)


def _train_extra(name: str, cfg: Ch06Config, seconds: float, stage_start: Sequence[int], losses: Sequence,
                 episodes: Sequence) -> dict[str, Any]:
    return {
        "agent": name, "label": AGENTS[name].label, "train_seconds": round(seconds, 1),
        "steps_per_second": round(sum(cfg.stage_steps) / max(seconds, 1e-9), 2),
        "stage_start": [int(x) for x in stage_start], "curriculum": list(CURRICULUM), "config": cfg.as_dict(),
        "actor_loss": [[int(t), float(a)] for t, a, *_ in losses],
        "train_episodes": [[int(t), float(r), str(o)] for t, r, o in episodes],
    }


def _model_class(spec: AgentSpec) -> Any:
    from stable_baselines3 import SAC, TD3

    return {"sac": SAC, "td3": TD3, "safersac": SaferSAC}[spec.algorithm]


def _train_chunked(name: str, seed: int, budget: str, progress: bool, folder: Path, chunk: int
                   ) -> tuple[Any, dict]:
    import json

    from navlab.agents.sb3.checkpoint import end_chunk, load_checkpoint, read_run_state
    from navlab.seeding import seed_everything

    spec, cfg = AGENTS[name], CONFIG(budget)
    total = int(sum(cfg.stage_steps))
    starts = [int(x) for x in np.concatenate([[0], np.cumsum(cfg.stage_steps)[:-1]])]
    training = {k: v for k, v in cfg.as_dict().items() if k != "eval_episodes"}  # evaluation may change later
    ident = {"agent": name, "seed": int(seed), "budget": budget, "config": training,
             "env_params": recorded_env_params(spec, cfg)}
    state = read_run_state(folder, ident)
    if state is not None:
        done = int(state["steps_done"])
        env = make_env(spec, cfg, CURRICULUM[_stage_of(done, cfg.stage_steps)])
        model = load_checkpoint(_model_class(spec), folder, env, replay=done < total)
        if done < total and isinstance(model.replay_buffer, FPERReplayBuffer):
            model.replay_buffer.clear_staged()  # the cut episode never ends
        seed_everything(seed + 7919 * (done // chunk + 1), env)
        state["resumed_at"].append(done)
    else:
        seed_everything(seed)
        env = make_env(spec, cfg, CURRICULUM[0])
        model = build_model(spec, env, cfg, seed)
        state = {**json.loads(json.dumps(ident)), "steps_done": 0, "stage_start": [], "actor_loss": [], "train_episodes": [],
                 "wall_s": 0.0, "resumed_at": [], "chunk_wall": []}
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=total, initial=int(state["steps_done"]), desc=f"{spec.label} seed {seed}", leave=False)
    while state["steps_done"] < total:
        done = int(state["steps_done"])
        stage = _stage_of(done, cfg.stage_steps)
        stage_end = starts[stage] + cfg.stage_steps[stage]
        if done == starts[stage]:  # a stage opens: its level, random actions without updates
            if stage > 0:
                model.set_env(make_env(spec, cfg, CURRICULUM[stage]))
            model.learning_starts = starts[stage] + cfg.random_steps
            state["stage_start"].append(starts[stage])
        if spec.algorithm == "safersac":
            model.beta_span = (starts[stage], stage_end)  # β annealed over the stage, as one learn() call would
        n = min(chunk, stage_end - done)
        losses, episodes = LossRecorder(), EpisodeRecorder()
        t0 = time.perf_counter()
        model.learn(n, callback=[losses, episodes], reset_num_timesteps=(done == 0), progress_bar=False)
        state["wall_s"] = round(state["wall_s"] + time.perf_counter() - t0, 1)
        state["steps_done"] = int(model.num_timesteps)
        state["actor_loss"] += [[int(t), float(a)] for t, a, _ in losses.history]
        state["train_episodes"] += [[int(t), float(r), str(o)] for t, r, o in episodes.episodes]
        state["chunk_wall"].append([state["steps_done"], state["wall_s"]])
        if isinstance(model.replay_buffer, FPERReplayBuffer):
            state["buffer_sizes"] = model.replay_buffer.buffer_sizes()
        end_chunk(model, folder, state, last=state["steps_done"] >= total)
        if bar is not None:
            bar.update(n)
    if bar is not None:
        bar.close()
    extra = _train_extra(name, cfg, state["wall_s"], state["stage_start"], state["actor_loss"],
                         state["train_episodes"])
    extra["resumed_at"] = list(state["resumed_at"])
    extra["checkpoint_every"] = chunk
    if "buffer_sizes" in state:
        extra["buffer_sizes"] = state["buffer_sizes"]
    return model, compact_history(extra)


# ---------------------------------------------------------------------------------------------- histories
HISTORY_POINTS = 400
"""At most this many rows of each training history go into an agent's record (``compact_history``)."""


def roughness(actor_loss: Sequence[Sequence[float]], start: int = 0, stop: float = math.inf) -> float:
    """Std of the step-to-step change of the actor loss for timesteps in ``[start, stop)`` (Fig. 6's "smoothness").

    ``actor_loss``: the *full* per-update history, rows ``(timestep, loss)``; a record keeps only a binned
    curve, so the statistic is computed at training time (:func:`compact_history`) and read back with
    :func:`record_roughness`.
    """
    arr = np.asarray([row[1] for row in actor_loss if start <= row[0] < stop], float)
    return float(np.std(np.diff(arr))) if arr.size > 2 else float("nan")


def _bins(n: int, n_bins: int) -> list[np.ndarray]:
    return [b for b in np.array_split(np.arange(n), min(n, n_bins)) if len(b)]


def _sig(x: float, digits: int = 5) -> float | None:
    return float(f"{x:.{digits}g}") if np.isfinite(x) else None


def compact_history(extra: Mapping[str, Any], max_points: int = HISTORY_POINTS) -> dict[str, Any]:
    """A record's ``extra`` with its training histories bounded to ``max_points`` rows each.

    * ``actor_loss_roughness``: :func:`roughness` of the **full** per-update history, per curriculum stage
      (``{"elementary": ..., "intermediate": ..., "advanced": ...}``; the smoothness claim uses "advanced");
      ``actor_loss_updates``: how many updates the full history had.
    * ``actor_loss``: rows ``[timestep, mean, std]`` of consecutive updates binned within each stage (bins per
      stage in proportion to its updates; ``timestep`` = the bin's last update; mean to 5 significant digits,
      std to 3) — at most ``max_points`` rows.
    * ``train_episodes``: kept as ``[timestep, return, outcome]`` per episode up to ``max_points`` episodes;
      beyond, binned into ``[last timestep, mean return, fraction of goals reached]`` rows (5 significant digits).
    * ``history_format`` says which of these forms each key holds.

    Idempotent: an ``extra`` already compacted (it has ``actor_loss_roughness``) is returned unchanged (a copy).
    """
    out = dict(extra)
    if "actor_loss_roughness" in out:
        return out
    full = [(int(t), float(a)) for t, a, *_ in out.get("actor_loss", [])]
    starts = [int(s) for s in out.get("stage_start", [0])] or [0]
    names = list(out.get("curriculum", [])) or [f"stage{i}" for i in range(len(starts))]
    edges = starts[1:] + [math.inf]
    rough = {n: roughness(full, a, b) for n, a, b in zip(names, starts, edges)}
    out["actor_loss_roughness"] = {n: (v if np.isfinite(v) else None) for n, v in rough.items()}
    out["actor_loss_updates"] = len(full)
    rows: list[list[Any]] = []
    t = np.asarray([r[0] for r in full], float)
    a = np.asarray([r[1] for r in full], float)
    for lo, hi in zip(starts, edges):
        idx = np.flatnonzero((t >= lo) & (t < hi))
        if not len(idx):
            continue
        n_bins = max(1, int(max_points * len(idx) / max(len(full), 1)))
        for b in _bins(len(idx), n_bins):
            sel = idx[b]
            rows.append([int(t[sel[-1]]), _sig(a[sel].mean()), _sig(a[sel].std(), 3)])
    out["actor_loss"] = rows[:max_points]
    eps = list(out.get("train_episodes", []))
    fmt = {"actor_loss": f"[timestep, mean, std] of consecutive updates binned within each stage, <= {max_points} rows; "
                         "full history summarised in actor_loss_roughness"}
    if len(eps) > max_points:
        out["train_episodes"] = [[int(eps[b[-1]][0]), _sig(float(np.mean([eps[i][1] for i in b]))),
                                  _sig(float(np.mean([eps[i][2] == "target_reached" for i in b])), 3)]
                                 for b in _bins(len(eps), max_points)]
        fmt["train_episodes"] = f"[last timestep, mean return, fraction reaching the goal] per bin of {len(eps)} episodes"
    else:
        out["train_episodes"] = [list(e) for e in eps]
        fmt["train_episodes"] = "[timestep, return, outcome] per episode"
    out["history_format"] = fmt
    return out


def record_roughness(extra: Mapping[str, Any], stage: str = "advanced") -> float:
    """The actor-loss roughness of ``stage`` from a record's ``extra`` (stored statistic, else the full history)."""
    stored = extra.get("actor_loss_roughness")
    if stored is not None:
        v = stored.get(stage)
        return float(v) if v is not None else float("nan")
    names = list(extra.get("curriculum", CURRICULUM))
    starts = list(extra.get("stage_start", [0]))
    i = names.index(stage) if stage in names else len(starts) - 1
    stop = starts[i + 1] if i + 1 < len(starts) else math.inf
    return roughness(extra.get("actor_loss", []), starts[i], stop)


def compact_records(source: str = "shipped", max_points: int = HISTORY_POINTS) -> list[Path]:
    """Rewrite the ch06 records (``.json``) of ``source`` ("shipped"/"user") with bounded histories.

    The agents' ``.zip`` files are not touched; every other key of a record stays as it is. Command:
    ``python -m navlab.experiments.ch06 compact-records [--source user]``. Returns the rewritten paths.
    """
    import json

    from navlab.fileio import atomic_write_text
    from navlab.pretrained import list_pretrained

    written = []
    for rec in list_pretrained(CHAPTER, source=source):
        path = rec.path.with_suffix(".json")
        meta = json.loads(path.read_text())
        if "actor_loss_roughness" in meta.get("extra", {}):
            continue
        meta["extra"] = compact_history(meta["extra"], max_points)
        atomic_write_text(path, json.dumps(meta, indent=2, sort_keys=True) + "\n")
        written.append(path)
    return written


def agent_key(record_name: str) -> str:
    """The :data:`AGENTS` key of a record's file name (:func:`file_name` read back): ``safersac_full_s0`` →
    ``safersac``."""
    base = record_name.rsplit("_s", 1)[0]
    return base[: -len("_full")] if base.endswith("_full") else base


def file_name(name: str, seed: int, budget: str | None = None) -> str:
    """``safersac_s0`` for the quick set (smoke and quick), ``safersac_full_s0`` for the full set
    (:func:`navlab.budget.agent_set`): the full agents ship beside the quick ones the classroom reads."""
    return agent_name(name, agent_set_tag(budget), f"s{seed}")


def get_agent(name: str, seed: int, budget: str, progress: bool = False, command: str | None = None,
              ship: bool = False) -> tuple[Any, Any]:
    """The pretrained agent (user-trained first, then shipped) or a freshly trained one; ``(model, record)``."""
    spec, cfg = AGENTS[name], CONFIG(budget)

    def fn():
        model, extra = train_agent(name, seed, budget, progress)
        extra["quality_floor"] = quality_floor(model, name, budget)
        return model, extra
    return get_or_train(CHAPTER, file_name(name, seed, budget), env_params=recorded_env_params(spec, cfg), train_fn=fn,
                        budget=budget, seed=seed, command=command or f"navlab train ch06 --budget {budget} --seed {seed}",
                        ship=ship)


# ---------------------------------------------------------------------------------------------- evaluation
def evaluate(model: Any, name: str, level: str, n_episodes: int, budget: str | None = None,
             keep_paths: int = 0) -> pd.DataFrame:
    """Fly ``n_episodes`` fixed tasks of ``level`` deterministically; one row per episode.

    Columns: agent, map, episode, return, outcome, success, collision, time (s), shortest (m), path (m),
    min_clearance (m). ``df.attrs["paths"]``: the first ``keep_paths`` trajectories (x, y arrays).
    """
    spec, cfg = AGENTS[name], CONFIG(budget)
    env = make_env(spec, cfg, level)
    rows, paths = [], []
    for k in range(n_episodes):
        obs, info = env.reset(seed=EVAL_SEED + k)
        done, ret, clear = False, 0.0, math.inf
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, r, term, trunc, info = env.step(action)
            ret += r
            clear = min(clear, info["d_min"])
            done = term or trunc
        base = env.unwrapped
        rows.append({"agent": name, "map": level, "episode": k, "return": ret, "outcome": info["outcome"],
                     "success": info["outcome"] == "target_reached", "collision": info["outcome"] == "collision",
                     "time": info["time"], "shortest": info["shortest"], "path": info["path_length"],
                     "min_clearance": clear})
        if k < keep_paths:
            paths.append(np.array(base.path))
    df = pd.DataFrame(rows)
    if keep_paths:
        df.attrs["paths"] = paths
    return df


def summarise(episodes: pd.DataFrame) -> pd.DataFrame:
    """ACR, SR (%), CR (%), NT (s, successful tasks), SPL per agent and map (pooled over seeds)."""
    out = []
    for (agent, level), g in episodes.groupby(["agent", "map"], sort=False):
        k, n = int(g["success"].sum()), len(g)
        lo, hi = C.wilson_interval(k, n)
        out.append({"agent": agent, "method": AGENTS[agent].label, "map": MAP_LABELS.get(level, level),
                    "episodes": n, "ACR": g["return"].mean(), "SR": 100 * k / n, "SR_low": 100 * lo,
                    "SR_high": 100 * hi, "CR": 100 * g["collision"].mean(),
                    "NT": g.loc[g["success"], "time"].mean() if k else float("nan"),
                    "SPL": spl(g["success"].astype(float), g["shortest"], g["path"])})
    return pd.DataFrame(out)


def with_paper(ours: pd.DataFrame, paper: pd.DataFrame, keys: Sequence[str]) -> pd.DataFrame:
    """Our rows beside the paper's (columns suffixed ``_paper``); paper-only rows (YOPO, EGO-Planner) kept."""
    cols = ["ACR", "SR", "CR", "NT", "SPL"]
    p = paper.rename(columns={c: f"{c}_paper" for c in cols})
    out = p.merge(ours, on=list(keys), how="outer", sort=False)
    # rows in the paper's order (then any row of ours the paper lacks): outer merges may sort the keys
    rank = {tuple(k): i for i, k in enumerate(p[list(keys)].itertuples(index=False, name=None))}
    pos = [rank.get(tuple(k), len(rank) + i) for i, k in enumerate(out[list(keys)].itertuples(index=False, name=None))]
    return out.iloc[np.argsort(pos, kind="stable")].reset_index(drop=True)


def quality_floor(model: Any, name: str, budget: str, episodes: int = 5) -> dict:
    """Floor recorded with an agent: its success rate on the first ``episodes`` Map-2 tasks.

    At quick budgets agents may succeed rarely; then ``min`` is None and ``reason`` says why (a finding)."""
    ep = evaluate(model, name, "map2", episodes, budget)
    rate = float(ep["success"].mean())
    floor = {"metric": "success_rate", "episodes": episodes, "map": "map2", "measured": round(rate, 3)}
    if rate >= 0.6:
        return {**floor, "min": 0.2}
    if rate >= 0.2:
        return {**floor, "min": 0.0}
    return {**floor, "min": None, "reason": f"reached the goal in {rate:.0%} of the check tasks at this budget: "
                                            "no floor (a finding, not a usable agent)"}


def agent_quality(record: Any, episodes: int) -> float:
    """The ``quality_floor`` metric of a pretrained record, measured again (the shipped-agent test)."""
    from navlab.pretrained import load_record_model

    name = agent_key(record.name)
    cfg = CONFIG(record.budget)
    model = load_record_model(record, recorded_env_params(AGENTS[name], cfg))
    return float(evaluate(model, name, "map2", episodes, record.budget)["success"].mean())


# ---------------------------------------------------------------------------------------------- sweep
def sweep_runs(budget: str, seeds: Sequence[int], options: Mapping[str, str] | None = None) -> list[SweepRun]:
    """Every agent of Tables 1-3 per seed (:func:`agents_for_seed`), or the ``agents`` option's subset.

    ``navlab sweep ch06 --budget full --seeds 0-2 --n-jobs 2`` enumerates the full set: 11 agents × 3 seeds.
    Each run trains its agent into the store if it is missing (:func:`get_agent`) and evaluates it;
    finished runs are skipped on a rerun (one JSON result per run), and an agent trained by a run that
    died during evaluation is loaded, not retrained.
    """
    names = _table_agents()
    which = (options or {}).get("agents")
    if which:
        unknown = sorted(set(which.split(",")) - set(names))
        if unknown:
            raise ValueError(f"unknown agents {unknown}; choose from {', '.join(names)}")
        chosen = which.split(",")
    ship = str((options or {}).get("ship", "0")).lower()
    if ship not in ("0", "1", "true", "false"):
        raise ValueError(f"ship must be 0 or 1, got {ship!r}")
    extra = {"ship": True} if ship in ("1", "true") else {}
    return [SweepRun(f"{n}_s{s}_{budget}", {"agent": n, "seed": int(s), "budget": budget, **extra})
            for s in seeds for n in (chosen if which else agents_for_seed(budget, int(s)))]


def sweep_run_one(params: Mapping[str, Any]) -> dict:
    """One sweep run: get (or train) the agent and evaluate it (Table 1's methods on all three maps, the
    ablation/θ_obs agents on Map 2); the episode rows as JSON."""
    name, budget = params["agent"], params["budget"]
    seed = int(params["seed"])
    model, record = get_agent(name, seed, budget, ship=bool(params.get("ship", False)),
                              command=f"navlab train ch06 --budget {budget} --seed {seed}"
                                      f"{' --ship' if params.get('ship') else ''}")
    maps = VALIDATION if name in TABLE1_AGENTS else ("map2",)
    ep = pd.concat([evaluate(model, name, level, CONFIG(budget).eval_episodes, budget) for level in maps],
                   ignore_index=True)
    ep["seed"] = int(params["seed"])
    return {"episodes": ep.to_dict(orient="list"), "budget_trained": record.budget, "source": record.source}


def sweep_summarise(results: list[dict]) -> pd.DataFrame:
    frames = [pd.DataFrame(r["result"]["episodes"]) for r in results]
    return summarise(pd.concat(frames, ignore_index=True)) if frames else pd.DataFrame()


SWEEP = Sweep(runs=sweep_runs, run_one=sweep_run_one,
              options={"agents": "comma-separated subset of the agents (default: all of Tables 1-3)",
                       "ship": "1: a trained agent goes into the shipped set, data/pretrained/ch06/ (default 0: yours)"},
              summarise=sweep_summarise)


# ---------------------------------------------------------------------------------------------- claims
CLAIM_SR = "Success rate SaferSAC > SAC > TD3 on every validation map"
CLAIM_ABLATION = "Removing AASP costs most success, then FPER, then SI (Map 2)"
CLAIM_THETA = "θ_obs = 8 m gives the highest success rate (an inverted U over 5-10 m)"
CLAIM_SMOOTH = "SaferSAC's actor loss is the smoothest (std of its step-to-step change, advanced stage)"
CLAIM_NT = ("SaferSAC navigates faster than SAC on every validation map (NT ratio < 1), judged per map on the tasks "
            "both reached: the paper's NT averages each method over its own successful flights only, so each is timed "
            "on a different set of tasks (the less successful method only on those it could do, often the easier ones), "
            "a bias that can favour the less successful method; the paper's absolute NT imply mean speeds ≈ 5.6 m/s, above its own 5 m/s limit, so only "
            "ratios are compared")


def _rates(episodes: pd.DataFrame, agent: str, level: str = "map2") -> tuple[int, int]:
    g = episodes[(episodes["agent"] == agent) & (episodes["map"] == level)]
    return int(g["success"].sum()), len(g)


def _seed_rates(episodes: pd.DataFrame, agent: str, level: str = "map2") -> list[float]:
    """Success rate (%) of ``agent`` on ``level`` per seed (one value when the episodes carry no seed)."""
    g = episodes[(episodes["agent"] == agent) & (episodes["map"] == level)]
    if not len(g):
        return []
    if "seed" not in g:
        return [100 * float(g["success"].mean())]
    return [100 * float(v) for v in g.groupby("seed")["success"].mean()]


def paper_success_rates() -> dict[str, dict]:
    """The paper's own success rates, as fractions, from ``data/paper_tables/safersac/`` (Tables 1-3).

    ``{"table1": {(level, agent): p}, "table2": {agent: p}, "table3": {agent: p}}`` for our agents' names
    (Table 2's and 3's rows are Map 2). Used to say whether an undetermined success-rate verdict is
    underpowered (our episodes fewer than :func:`navlab.claims.required_n` at the paper's rates) or inside the noise.
    """
    from navlab import papers

    by_label = {spec.label: name for name, spec in AGENTS.items()}
    t1 = papers.table(STUDY, "table1")
    level_of = {label: level for level, label in MAP_LABELS.items()}
    table1 = {(level_of[r.map], by_label[r.method]): float(r.SR) / 100 for r in t1.itertuples()
              if r.method in by_label and r.map in level_of and pd.notna(r.SR)}
    t2 = papers.table(STUDY, "table2")
    table2 = {by_label[r.method]: float(r.SR) / 100 for r in t2.itertuples() if r.method in by_label}
    t3 = papers.table(STUDY, "table3")
    table3 = {("safersac" if float(r.theta_obs) == 8.0 else f"safersac_theta{int(r.theta_obs)}"): float(r.SR) / 100
              for r in t3.itertuples()}
    return {"table1": table1, "table2": table2, "table3": table3}


def sr_greater(episodes: pd.DataFrame, a: str, b: str, level: str = "map2",
               paper: tuple[float, float] | None = None) -> C.Decision:
    """Is ``a``'s success rate on ``level`` above ``b``'s beyond *both* kinds of noise?

    ``yes`` (``no``) only when the pooled Wilson 95 % intervals (:func:`navlab.claims.rate_greater`) and the
    per-seed ranges mean ± std (:func:`navlab.claims.greater`, at least 2 seeds each) both say so; otherwise
    ``undetermined``. So one seed never decides, however far apart its two rates are. ``paper``: the paper's
    own rates of ``a`` and ``b`` (fractions), so that an overlap of the pooled intervals says whether it is
    underpowered (fewer episodes than :func:`navlab.claims.required_n` at those rates) or inside the noise.
    """
    na, nb = AGENTS[a].label, AGENTS[b].label
    pooled = C.rate_greater(*_rates(episodes, a, level), *_rates(episodes, b, level), names=(na, nb), paper=paper)
    ra, rb = _seed_rates(episodes, a, level), _seed_rates(episodes, b, level)
    per_seed = (C.greater(ra, rb, names=(f"{na} SR %", f"{nb} SR %"), fmt="{:.1f}") if ra and rb
                else C.undetermined("no episodes"))
    return C.agree({"pooled": pooled, "per seed": per_seed},
                   rule="pooled Wilson 95 % intervals apart AND per-seed SR ranges (mean ± std, >= 2 seeds) apart, "
                        "in the same direction")


def _pair(table: Mapping, a: Any, b: Any) -> tuple[float, float] | None:
    return (table[a], table[b]) if a in table and b in table else None


def nt_common_ratios(episodes: pd.DataFrame, level: str, a: str = "safersac", b: str = "sac") -> tuple[list[float], int]:
    """Per seed: ``a``'s mean time over ``b``'s on the tasks of ``level`` that *both* reached (same task index and
    seed: the same goal and start yaw), and the number of such tasks over all seeds. Timing both on the same
    tasks removes the bias of averaging over each agent's own successes."""
    g = episodes[(episodes["map"] == level) & episodes["success"].astype(bool)]
    seed_col = "seed" if "seed" in g else None
    keys = ["episode"] + ([seed_col] if seed_col else [])
    both = g[g["agent"] == a][keys + ["time"]].merge(g[g["agent"] == b][keys + ["time"]], on=keys,
                                                     suffixes=("_a", "_b"))
    if not len(both):
        return [], 0
    groups = both.groupby(seed_col) if seed_col else [(0, both)]
    ratios = [float(s["time_a"].mean() / s["time_b"].mean()) for _, s in groups if s["time_b"].mean() > 0]
    return ratios, len(both)


def _nt_decision(ratios: Sequence[float], label: str) -> C.Decision:
    name = f"NT ratio SaferSAC/SAC on {label} (tasks both reached, per seed)"
    if len(ratios) < 2:
        return C.undetermined(f"rule: {name} below 1 for the whole range mean ± std, at least 2 seeds; "
                              f"{len(ratios)} seed(s) with common successful tasks: one seed decides nothing "
                              "(at least 2 seeds needed)", C.UNDERPOWERED if ratios else "")
    return C.below(ratios, 1.0, name=name)


def claims(episodes: pd.DataFrame, records: Mapping[str, list[Any]], missing: Sequence[str] = (),
           ablation_episodes: pd.DataFrame | None = None) -> pd.DataFrame:
    """The paper's findings judged on our episodes (``records``: agent → its pretrained records, per seed).

    ``ablation_episodes`` (default ``episodes``): the Map-2 episodes Tables 2-3 use, on :func:`ablation_seeds`
    (SaferSAC's own row restricted to the same seeds). Success-rate comparisons use :func:`sr_greater` with the
    paper's own rates (:func:`paper_success_rates`), so an undetermined one says underpowered or inside the noise.
    Every claim here is universal (every map, every pair of a ranking, every other θ, both rivals), so the cases
    are joined with :func:`navlab.claims.every`: one refuted case refutes the claim.
    A claim whose agents are not all available is ``undetermined`` and names the missing agents."""
    rows = []
    have = set(episodes["agent"]) if len(episodes) else set()
    abl = episodes if ablation_episodes is None else ablation_episodes

    def need(names: Sequence[str]) -> str | None:
        lack = [n for n in names if n not in have]
        return (f"agents not available: {', '.join(lack)} (train them: navlab train ch06)") if lack else None
    # 1. SR SaferSAC > SAC > TD3 on every map
    if need(TABLE1_AGENTS):
        why = need(TABLE1_AGENTS)
        return C.claims_table([
            C.claim(CLAIM_SR, "Table 1", "n/a", C.undetermined(why)),
            *[C.claim(c, p, "n/a", C.undetermined(need(ag) or why)) for c, p, ag in (
                (CLAIM_ABLATION, "Table 2", TABLE2_AGENTS), (CLAIM_THETA, "Table 3", TABLE3_AGENTS),
                (CLAIM_SMOOTH, "Figs. 5-6", TABLE1_AGENTS), (CLAIM_NT, "Table 1", TABLE1_AGENTS))]])
    paper = paper_success_rates()
    t1 = paper["table1"]
    per_map = {}
    for level in VALIDATION:
        per_map[MAP_LABELS[level]] = C.every(
            {"SaferSAC > SAC": sr_greater(episodes, "safersac", "sac", level, _pair(t1, (level, "safersac"), (level, "sac"))),
             "SAC > TD3": sr_greater(episodes, "sac", "td3", level, _pair(t1, (level, "sac"), (level, "td3")))},
            what="pairs")
    s = summarise(episodes[episodes["agent"].isin(TABLE1_AGENTS)])
    n_seeds = episodes["seed"].nunique() if "seed" in episodes else 1
    ours = f"{n_seeds} seed(s) pooled; " + "; ".join(
        f"{m}: " + ", ".join(f"{r.method} {r.SR:.0f} %" for r in s[s["map"] == m].itertuples()) for m in per_map)
    rows.append(C.claim(CLAIM_SR, "Table 1: e.g. Map 2 93.3 > 63.3 > 56.7 %", ours, C.every(per_map, what="maps")))
    # 2. AASP costs most, then FPER, then SI (Map 2, ablation seeds): every step of the ranking
    t2 = paper["table2"]
    k = {n: _rates(abl, n) for n in TABLE2_AGENTS}
    abl_seeds = sorted(abl["seed"].unique()) if "seed" in abl and len(abl) else []
    seeds_txt = f" (seeds {', '.join(map(str, abl_seeds))})" if abl_seeds else ""
    steps = (("full > w/o SI", "safersac", "safersac_wo_si"), ("w/o SI > w/o FPER", "safersac_wo_si", "safersac_wo_fper"),
             ("w/o FPER > w/o AASP", "safersac_wo_fper", "safersac_wo_aasp"))
    order = C.undetermined(need(TABLE2_AGENTS)) if need(TABLE2_AGENTS) else C.every(
        {label: sr_greater(abl, a, b, paper=_pair(t2, a, b)) for label, a, b in steps}, what="steps of the ranking")
    rows.append(C.claim(CLAIM_ABLATION, "Table 2: SR 93.3 (full) > 90.0 (w/o SI) > 83.3 (w/o FPER) > 63.3 % (w/o AASP)",
                        ", ".join(f"{AGENTS[n].label} {C.fmt_rate(*k[n])}" for n in TABLE2_AGENTS) + seeds_txt, order))
    # 3. θ_obs = 8 m is best (Map 2, ablation seeds): above every other θ
    t3 = paper["table3"]
    kt = {n: _rates(abl, n) for n in TABLE3_AGENTS}
    best = C.undetermined(need(TABLE3_AGENTS)) if need(TABLE3_AGENTS) else C.every(
        {AGENTS[n].label: sr_greater(abl, "safersac", n, paper=_pair(t3, "safersac", n))
         for n in TABLE3_AGENTS if n != "safersac"}, what="other θ values")
    rows.append(C.claim(CLAIM_THETA, "Table 3: SR 50.0, 66.7, 70.0, 93.3, 83.3, 76.7 % for θ = 5..10 m",
                        ", ".join(f"{int(t)} m: {100 * kt[n][0] / max(kt[n][1], 1):.0f} %" for t, n in zip(THETAS, TABLE3_AGENTS))
                        + seeds_txt, best))
    # 4. actor loss smoothest (last stage, per seed): smoother than each rival
    rough = {n: [record_roughness(r.extra) for r in records.get(n, [])] for n in TABLE1_AGENTS}
    if all(len(v) and np.isfinite(v).any() for v in rough.values()):
        dec = C.every({f"vs {AGENTS[n].label}": C.greater(rough["safersac"], rough[n], names=("SaferSAC", AGENTS[n].label),
                                                           higher_is_better=False) for n in ("sac", "td3")}, what="rivals")
        ours = ", ".join(f"{AGENTS[n].label} {C.fmt_spread(v, '{:.3g}')}" for n, v in rough.items())
    else:
        dec, ours = C.undetermined("no training histories recorded"), "n/a"
    rows.append(C.claim(CLAIM_SMOOTH, "Figs. 5-6 (no numbers): 'converges smoothly near zero with minimal variance'",
                        ours, dec))
    # 5. navigation time, as a ratio only, per map on the tasks both reached
    nt = {n: episodes[(episodes["agent"] == n) & episodes["success"].astype(bool)].groupby("map")["time"].mean()
          for n in ("safersac", "sac")}
    own = (nt["safersac"] / nt["sac"]).dropna()
    per_map_nt, texts = {}, []
    for level in VALIDATION:
        ratios, n_tasks = nt_common_ratios(episodes, level)
        label = MAP_LABELS[level]
        per_map_nt[label] = _nt_decision(ratios, label)
        own_txt = f"{own[level]:.2f} over own successes" if level in own else "no ratio over own successes"
        common_txt = (f"{C.fmt_spread(ratios)} on {n_tasks} tasks both reached" if ratios
                      else "no task both reached")
        texts.append(f"{label}: {own_txt}, {common_txt}")
    rows.append(C.claim(CLAIM_NT, "Table 1: NT ratio SaferSAC/SAC 0.83, 0.88, 0.90 (Maps 1-3, over own successes)",
                        "; ".join(texts), C.every(per_map_nt, what="maps")))
    return C.claims_table(rows)


# ---------------------------------------------------------------------------------------------- run/train
def _table_agents() -> list[str]:
    return list(dict.fromkeys(TABLE1_AGENTS + TABLE2_AGENTS + TABLE3_AGENTS))


def available_agent(name: str, seed: int, budget: str) -> Any | None:
    """The stored record of ``name``/``seed`` usable at ``budget`` (trained at it or larger, same env), else None."""
    from navlab.budget import BUDGETS
    from navlab.pretrained import diff_params

    rec = find_pretrained(CHAPTER, file_name(name, seed, budget))
    if rec is None or BUDGETS.index(rec.budget) < BUDGETS.index(budget):
        return None
    if diff_params(rec.env_params, recorded_env_params(AGENTS[name], CONFIG(budget))):
        return None
    return rec


def seed_spread(episodes: pd.DataFrame) -> pd.DataFrame:
    """Std over seeds of each metric per agent and map (``ACR_sd`` ... ``SPL_sd``) and the number of seeds.

    Each seed is summarised on its own (:func:`summarise`), then the per-seed values' sample std (ddof=1) is
    taken; NaN for one seed. With the same tasks per seed the pooled ACR, SR, CR and SPL equal the means of the
    per-seed values, so a Table 1 cell reads "pooled (= mean over seeds) ± std over seeds".
    """
    cols = ["ACR", "SR", "CR", "NT", "SPL"]
    if not len(episodes) or "seed" not in episodes:
        return pd.DataFrame(columns=["agent", "map", "seeds"] + [f"{c}_sd" for c in cols])
    per_seed = pd.concat([summarise(g).assign(seed=s) for s, g in episodes.groupby("seed")], ignore_index=True)
    out = per_seed.groupby(["agent", "map"], sort=False).agg(
        seeds=("seed", "nunique"), **{f"{c}_sd": (c, lambda v: float(np.std(v, ddof=1)) if len(v) > 1 else np.nan)
                                      for c in cols}).reset_index()
    return out


def run(budget: str | None = None, seeds: Sequence[int] | None = None, progress: bool = True,
        sweep_dir: str | Path | None = None, n_jobs: int = 1, train_missing: bool = True,
        table23_seeds: Sequence[int] | None = None) -> ExperimentResult:
    """Tables 1-3 (ours beside the paper's), training curves, claims.

    Table 1 uses every seed of ``seeds`` (rates pooled over seeds with Wilson intervals, plus the std over
    seeds); Tables 2-3 use ``table23_seeds`` (default: the seeds of ``seeds`` in :func:`ablation_seeds`,
    else the first seed), SaferSAC's Map-2 row included, so every row of a table has the same seeds.
    Agents come from the pretrained store (user-trained first, then shipped) or, with ``train_missing``, are
    trained on the spot; without it a missing agent's rows are left out and the claims that need it say so.
    Tables 2-3 run through the sweep engine into ``sweep_dir`` (a temporary folder by default).
    """
    from navlab import papers
    from navlab.plotting import ch06 as plots

    budget = resolve_budget(budget)
    seeds = list(seeds) if seeds is not None else default_seeds(budget)
    if table23_seeds is None:
        table23_seeds = [s for s in seeds if s in ablation_seeds(budget)] or seeds[:1]
    t23 = [int(s) for s in table23_seeds]
    cfg = CONFIG(budget)
    result = ExperimentResult(CHAPTER, budget, seeds)
    frames, records = [], {n: [] for n in _table_agents()}
    paths: dict = {}
    missing: list[str] = []
    wanted_pairs = [(n, s) for s in seeds for n in TABLE1_AGENTS] + \
                   [(n, s) for s in t23 for n in _table_agents() if n not in TABLE1_AGENTS]
    usable = {(n, s): train_missing or available_agent(n, s, budget) is not None for n, s in wanted_pairs}
    for seed in seeds:
        for name in TABLE1_AGENTS:
            if not usable[(name, seed)]:
                missing.append(file_name(name, seed, budget))
                continue
            model, rec = get_agent(name, seed, budget, progress=progress)
            records[name].append(rec)
            for level in VALIDATION:
                ep = evaluate(model, name, level, cfg.eval_episodes, budget, keep_paths=2 if seed == seeds[0] else 0)
                trajectories = ep.attrs.pop("paths", [])  # arrays in attrs would break pandas.concat
                if seed == seeds[0]:
                    paths[(name, level)] = trajectories
                frames.append(ep.assign(seed=seed))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(sweep_dir) if sweep_dir is not None else Path(tmp)
        runs = []
        for r in sweep_runs(budget, t23, {"agents": ",".join(n for n in _table_agents() if n not in TABLE1_AGENTS)}):
            if usable[(r.params["agent"], r.params["seed"])]:
                runs.append(r)
            else:
                missing.append(file_name(r.params["agent"], r.params["seed"], budget))
        run_sweep(runs, sweep_run_one, out, n_jobs=n_jobs, progress=progress, desc="ch06 ablations + θ_obs")
        wanted = {r.run_id for r in runs}
        for res in load_results(out):
            if res["run_id"] in wanted:
                frames.append(pd.DataFrame(res["result"]["episodes"]))
    for name in _table_agents():
        if name not in TABLE1_AGENTS:
            for seed in t23:
                rec = available_agent(name, seed, budget)
                if rec is not None:
                    records[name].append(rec)
    episodes = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(
        columns=["agent", "map", "episode", "return", "outcome", "success", "collision", "time", "shortest", "path",
                 "min_clearance", "seed"])
    abl = episodes[episodes["seed"].isin(t23) & (episodes["map"] == "map2")]
    empty = pd.DataFrame(columns=["agent", "method", "map", "episodes", "ACR", "SR", "SR_low", "SR_high", "CR", "NT",
                                  "SPL"])
    t1_eps = episodes[episodes["agent"].isin(TABLE1_AGENTS)]
    t1 = summarise(t1_eps) if len(t1_eps) else empty.copy()
    t1 = t1.merge(seed_spread(t1_eps), on=["agent", "map"], how="left") if len(t1) else t1
    result.tables["table1_vs_paper"] = with_paper(t1.drop(columns="agent"), papers.table(STUDY, "table1"), ["map", "method"])
    s23 = summarise(abl) if len(abl) else empty.copy()
    t2 = s23[s23["agent"].isin(TABLE2_AGENTS)].copy()
    result.tables["table2_vs_paper"] = with_paper(t2.drop(columns=["agent", "map"]), papers.table(STUDY, "table2"),
                                                  ["method"])
    t3 = s23[s23["agent"].isin(TABLE3_AGENTS)].copy()
    t3["theta_obs"] = [AGENTS[a].theta_obs for a in t3["agent"]]
    result.tables["table3_vs_paper"] = with_paper(t3.drop(columns=["agent", "map", "method"]),
                                                  papers.table(STUDY, "table3").astype({"theta_obs": float}), ["theta_obs"])
    summary = summarise(episodes) if len(episodes) else empty.copy()
    result.tables["episodes"] = episodes
    result.tables["training"] = pd.DataFrame([{"agent": n, "seed": r.seed, "budget": r.budget, "source": r.source,
                                               "train_seconds": r.extra.get("train_seconds"),
                                               "steps_per_second": r.extra.get("steps_per_second"),
                                               "actor_loss_roughness": record_roughness(r.extra)}
                                              for n, rs in records.items() for r in rs],
                                             columns=["agent", "seed", "budget", "source", "train_seconds",
                                                      "steps_per_second", "actor_loss_roughness"])
    result.figures["training_curves"] = plots.training_curves({n: records[n] for n in TABLE1_AGENTS})
    result.figures["actor_loss"] = plots.actor_loss({n: records[n] for n in TABLE1_AGENTS})
    result.figures["sr_tables"] = plots.sr_bars(t1, [AGENTS[n].label for n in TABLE1_AGENTS],
                                                papers.table(STUDY, "table1"))
    result.extra.update(records=records, paths=paths, summary=summary, missing=missing, table1_seeds=seeds,
                        table23_seeds=t23)
    result.claims = claims(episodes, records, missing, ablation_episodes=abl)
    return result


def ablation_seeds(budget: str | None = None) -> list[int]:
    """Seeds of Tables 2-3 (ablations, θ_obs): seed 0 only at smoke and quick, 0-2 at full.

    At quick the eight ablation/θ_obs agents cost ≈ 100 min of the loaded 2-core box per seed, so only
    Table 1's three methods get seeds 1-2 (``navlab train ch06 --budget quick --seed 1-2`` trains just those);
    at full every agent gets three seeds.
    """
    return {"smoke": [0], "quick": [0], "full": [0, 1, 2]}[resolve_budget(budget)]


def agents_for_seed(budget: str, seed: int) -> list[str]:
    """The agents :func:`train` makes for ``seed``: all of Tables 1-3 on :func:`ablation_seeds`, else Table 1's."""
    return _table_agents() if seed in ablation_seeds(budget) else list(TABLE1_AGENTS)


def _usable(rec: Any, name: str, budget: str) -> bool:
    from navlab.pretrained import diff_params

    return (rec is not None and rec.budget == budget
            and not diff_params(rec.env_params, recorded_env_params(AGENTS[name], CONFIG(budget))))


def ship_user_agent(rec: Any, command: str) -> Path:
    """Copy a user-trained agent into the shipped set through the store (``save_pretrained(..., ship=True)``).

    The model is loaded (after the env-parameter check) and saved again; its record keeps the command, seed,
    budget and env parameters that produced it, its histories are compacted (:func:`compact_history`), and
    ``extra["shipped"]`` notes the shipping command and where the agent came from.
    """
    from navlab.pretrained import load_record_model

    name = agent_key(rec.name)
    model = load_record_model(rec, recorded_env_params(AGENTS[name], CONFIG(rec.budget)))
    extra = compact_history(rec.extra)
    extra["shipped"] = {"command": command, "from": f"results/pretrained/{CHAPTER}/{rec.path.name}"}
    return save_pretrained(model, CHAPTER, rec.name, command=rec.command, seed=rec.seed, budget=rec.budget,
                           env_params=rec.env_params, extra=extra, ship=True)


def train(budget: str, seeds: Sequence[int], progress: bool = True, command: str = "navlab train ch06",
          ship: bool = False, force: bool = False, agents: Sequence[str] | None = None) -> list[Path]:
    """Train (and record) the agents of Tables 1-3 for each seed; returns the ``.zip`` paths.

    ``agents`` defaults to :func:`agents_for_seed` (at quick, seeds other than 0 train Table 1's three methods).
    Resumable: an agent already recorded in the target folder at this budget with these env parameters is
    kept (``force=True`` retrains it). With ``ship=True`` a matching user-trained agent (same budget, same
    env parameters) is shipped as it is (:func:`ship_user_agent`) instead of being trained again.
    """
    from navlab.pretrained import find_pretrained as _find

    budget = resolve_budget(budget)
    written = []
    for seed in seeds:
        for name in (agents or agents_for_seed(budget, seed)):
            spec, cfg = AGENTS[name], CONFIG(budget)
            rec = _find(CHAPTER, file_name(name, seed, budget), "shipped" if ship else "user")
            if not force and _usable(rec, name, budget):
                written.append(rec.path)
                continue
            user = _find(CHAPTER, file_name(name, seed, budget), "user") if ship else None
            if not force and _usable(user, name, budget):
                written.append(ship_user_agent(user, command))
                continue
            model, extra = train_agent(name, seed, budget, progress)
            extra["quality_floor"] = quality_floor(model, name, budget)
            written.append(save_pretrained(model, CHAPTER, file_name(name, seed, budget),
                                           command=command, seed=seed,
                                           budget=budget, env_params=recorded_env_params(spec, cfg), extra=extra,
                                           ship=ship, force=force))
    return written


EXPERIMENT = Experiment(
    name=CHAPTER,
    title="SaferSAC vs SAC and TD3 in the 2.5D world: Tables 1-3 (maps, ablations, θ_obs)",
    study=STUDY,
    run=run,
    default_seeds=default_seeds,
    train=train,
    sweep=SWEEP,
    key_figures=("training_curves", "sr_tables"),
    agent_quality=agent_quality,
)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m navlab.experiments.ch06 compact-records [--source shipped|user]``."""
    import argparse

    ap = argparse.ArgumentParser(prog="python -m navlab.experiments.ch06")
    sub = ap.add_subparsers(dest="command", required=True)
    cp = sub.add_parser("compact-records", help="bound the training histories stored in ch06 agent records")
    cp.add_argument("--source", choices=("shipped", "user"), default="shipped")
    cp.add_argument("--max-points", type=int, default=HISTORY_POINTS)
    args = ap.parse_args(argv)
    paths = compact_records(args.source, args.max_points)
    for path in paths:
        print(f"rewrote {path}")
    print(f"{len(paths)} record(s) compacted ({args.source})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
