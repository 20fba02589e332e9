"""ch05 training: RL-IBVS with the two-rate DDPG, resumable, checkpoint chosen on validation episodes.

One run per seed lives in ``results/ch05/train/seed<N>/`` (git-ignored; ``$NAVLAB_CH05_RUNS`` moves
it): ``latest.zip`` + ``latest_replay.pkl`` (the model and its replay buffer after the last chunk),
``best.zip`` (the policy with the best validation score so far; each improvement is also kept as
``best_step<N>.zip``, so a smaller budget's selection survives a longer run), ``last_<budget>.zip`` (the
weights when the run reaches a budget's step count: the paper's agent is the last one, §5.3.1's "obtained at
episode 1400") and ``state.json`` (steps done,
per-episode return and Q, validation history, wall time). Training runs in chunks of ``cfg.eval_every``
steps (the budget's :class:`~navlab.experiments.ch05_config.Ch05Config`, which the caller passes in);
after each chunk the policy is scored on fixed *validation* episodes (:data:`VALIDATION_SEED`, never
the rhomboid test trajectory) and everything is written atomically,
so a killed run resumes from its last chunk (``train_seed`` again). A run trained to the quick
budget continues to the full one by asking for the larger budget: the budgets are step counts on
the same run (constant learning rates, so the first 100k steps of a full run are a quick run).
A resumed run is not bit-identical to an uninterrupted one (the episode in progress is cut and the
noise generators restart from the saved seed state), which the records say.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

from navlab.agents.sb3.checkpoint import run_lock, save_checkpoint
from navlab.budget import BUDGETS
from navlab.envs.servo import ServoEnv, ServoParams, rollout_tracking
from navlab.experiments.ch05_config import CONFIG, Ch05Config
from navlab.fileio import atomic_write_text
from navlab.paths import REPO_ROOT

__all__ = ["VALIDATION_SEED", "validation_starts", "validation_score", "run_dir", "train_seed", "read_state",
           "env_params", "load_best", "best_path", "selection", "last_path", "load_last"]

VALIDATION_SEED = 50_505
N_VALIDATION = 12
CENTRED_PX = 10.0  # an episode "centres" when its final error is within this many pixels


def env_params() -> dict[str, Any]:
    """The env parameters every ch05 agent is trained on (recorded with it)."""
    return ServoParams().to_dict()


def validation_starts(params: ServoParams | None = None, n: int = N_VALIDATION) -> np.ndarray:
    """The fixed validation start positions (n, 2), uniform in the training area, from :data:`VALIDATION_SEED`."""
    p = params or ServoParams()
    rng = np.random.default_rng(VALIDATION_SEED)
    return rng.uniform(-p.start_half_width, p.start_half_width, size=(n, 2))


def validation_score(model: Any, params: ServoParams | None = None) -> dict[str, float]:
    """Run the deterministic actor from the validation starts on a static bucket for one episode (400 steps).

    Returns ``{"score", "final_err_px", "centred", "lost"}``: ``final_err_px`` is the mean over
    episodes of the mean error norm over the last 100 steps (px; an episode that lost the target
    counts 400 px), ``centred`` the fraction within :data:`CENTRED_PX`, ``score = -final_err_px``
    (higher is better).
    """
    from navlab.agents.sb3.ddpg import actor_controller

    p = params or ServoParams()
    starts = validation_starts(p)
    path = np.zeros((p.max_steps, 2))
    run = rollout_tracking(actor_controller(model), path, starts, p, 0.0,
                           [np.random.default_rng(0) for _ in range(len(starts))])
    err = np.linalg.norm(run.error_px[-100:], axis=2).mean(axis=0)
    err = np.where(run.lost, 400.0, err)
    return {"score": float(-err.mean()), "final_err_px": float(err.mean()),
            "centred": float(np.mean(err < CENTRED_PX)), "lost": float(run.lost.mean())}


def run_dir(seed: int, cfg: Ch05Config | None = None) -> Path:
    """``results/ch05/train/seed<N>`` for quick and full (the quick run is the start of the full one, so
    ``cfg=None`` names it too); smoke runs live apart in ``results/ch05/train/smoke/seed<N>``, and so does
    a config built by hand (``.../<its budget label>/seed<N>``), which must not grow the shipped agents' run.
    ``$NAVLAB_CH05_RUNS`` moves the root."""
    root = os.environ.get("NAVLAB_CH05_RUNS")
    base = Path(root) if root else REPO_ROOT / "results" / "ch05" / "train"
    if cfg is not None and cfg.budget not in ("quick", "full"):
        base = base / cfg.budget
    return base / f"seed{int(seed)}"


def read_state(seed: int, cfg: Ch05Config | None = None) -> dict[str, Any] | None:
    """The ``state.json`` of run ``seed`` (:func:`run_dir`), or None if it has none."""
    path = run_dir(seed, cfg) / "state.json"
    return json.loads(path.read_text()) if path.exists() else None


def selection(state: dict[str, Any], cfg: Ch05Config) -> dict[str, Any]:
    """The validation entry selected for ``cfg``: the best score among evaluations at or before
    ``cfg.train_steps`` (the earliest on a tie)."""
    limit = cfg.train_steps
    vals = [v for v in state["validation"] if v["step"] <= limit]
    if not vals:
        raise ValueError(f"run seed{state['seed']} has no validation at or before {limit} steps")
    return max(vals, key=lambda v: (v["score"], -v["step"]))


def best_path(seed: int, cfg: Ch05Config | None = None) -> Path:
    """The policy selected for ``cfg``: ``best_step<N>.zip`` of :func:`selection` (every improvement
    is kept under its step), else ``best_<budget>.zip``, else ``best.zip`` (``cfg=None``: ``best.zip``)."""
    folder = run_dir(seed, cfg)
    state = read_state(seed, cfg)
    if cfg is not None and state is not None and state["validation"]:
        step_file = folder / f"best_step{selection(state, cfg)['step']}.zip"
        if step_file.exists():
            return step_file
    if cfg is not None and (folder / f"best_{cfg.budget}.zip").exists():
        return folder / f"best_{cfg.budget}.zip"
    return folder / "best.zip"


def last_path(seed: int, cfg: Ch05Config) -> Path:
    """The run's weights at ``cfg.train_steps``: ``last_<budget>.zip``, or ``latest.zip`` while the run stands
    exactly there (a run made before ``last_<budget>.zip`` was kept). Raises ``FileNotFoundError`` when neither
    holds them (the run stopped short of the budget, or went past it without keeping them)."""
    folder = run_dir(seed, cfg)
    kept = folder / f"last_{cfg.budget}.zip"  # written at the budget's own step count (CONFIG), not a hand-made one
    if kept.exists() and cfg.budget in BUDGETS and CONFIG(cfg.budget).train_steps == cfg.train_steps:
        return kept
    state = read_state(seed, cfg)
    if state is not None and state["steps_done"] == cfg.train_steps and (folder / "latest.zip").exists():
        return folder / "latest.zip"
    done = state["steps_done"] if state is not None else 0
    raise FileNotFoundError(f"run {folder} holds no weights at {cfg.train_steps} steps (it stands at {done}); "
                            f"train it to the {cfg.budget} budget first")


def load_last(seed: int, cfg: Ch05Config) -> Any:
    """The last weights of run ``seed`` at ``cfg.train_steps`` (a :class:`TwoRateDDPG`; see :func:`last_path`)."""
    from navlab.agents.sb3.ddpg import TwoRateDDPG

    return TwoRateDDPG.load(last_path(seed, cfg), device="cpu")


def load_best(seed: int, cfg: Ch05Config | None = None) -> Any:
    """The best-validated policy of run ``seed`` (a :class:`TwoRateDDPG`) for ``cfg`` (see :func:`best_path`)."""
    from navlab.agents.sb3.ddpg import TwoRateDDPG

    return TwoRateDDPG.load(best_path(seed, cfg), device="cpu")


def train_seed(seed: int, cfg: Ch05Config, progress: bool = False, steps: int | None = None) -> dict[str, Any]:
    """Train (or resume) run ``seed`` up to ``cfg.train_steps`` (or ``steps``) environment steps, in chunks
    of ``cfg.eval_every``.

    Returns the run's state dict (see the module docstring); ``best.zip`` holds the selected policy.
    """
    import torch

    torch.set_num_threads(1)
    folder = run_dir(seed, cfg)
    with run_lock(folder, "wait for it or set $NAVLAB_CH05_RUNS to another folder"):
        return _train_seed(seed, cfg, progress, steps, folder)


def _train_seed(seed: int, cfg: Ch05Config, progress: bool, steps: int | None, folder: Path) -> dict[str, Any]:
    from navlab.agents.sb3.ddpg import DDPGConfig, EpisodeQLogger, TwoRateDDPG, make_ddpg
    from navlab.seeding import seed_everything

    target = int(steps if steps is not None else cfg.train_steps)
    every = cfg.eval_every
    config = DDPGConfig()
    params = ServoParams()
    env = ServoEnv(params)
    state = read_state(seed, cfg)
    latest = folder / "latest.zip"
    if state is not None and latest.exists():
        if state["env_params"] != json.loads(json.dumps(env_params())) or state["config"] != json.loads(json.dumps(config.to_dict())):
            raise ValueError(f"run {folder} was made with other env parameters or DDPG settings; move it away to retrain")
        model = TwoRateDDPG.load(latest, env=env, device="cpu")
        model.load_replay_buffer(str(folder / "latest_replay.pkl"))
        rng = seed_everything(seed + 7919 * (state["steps_done"] // max(every, 1)), env)
        env.reset(seed=int(rng.integers(2 ** 31)))
        state["resumed_at"].append(state["steps_done"])
    else:
        seed_everything(seed, env)
        env.reset(seed=seed)
        model = make_ddpg(env, config, seed=seed)
        state = {"seed": int(seed), "env_params": env_params(), "config": config.to_dict(), "steps_done": 0,
                 "episodes": [], "validation": [], "best": None, "wall_s": 0.0, "resumed_at": []}
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=target, initial=state["steps_done"], desc=f"DDPG seed {seed}", leave=False)
    while state["steps_done"] < target:
        chunk = min(every, target - state["steps_done"])
        logger = EpisodeQLogger()
        t0 = time.time()
        model.learn(chunk, reset_num_timesteps=False, callback=logger, progress_bar=False)
        state["steps_done"] = int(model.num_timesteps)
        state["episodes"] += [{k: round(v, 4) if isinstance(v, float) else v for k, v in e.items()} for e in logger.episodes]
        val = validation_score(model, params)
        state["validation"].append({"step": state["steps_done"], **{k: round(v, 4) for k, v in val.items()}})
        if state["best"] is None or val["score"] > state["best"]["score"]:
            save_checkpoint(model, folder / "best.zip")
            shutil.copyfile(folder / "best.zip", folder / f"best_step{state['steps_done']}.zip")
            state["best"] = {"step": state["steps_done"], **val}
        state["wall_s"] = round(state["wall_s"] + time.time() - t0, 1)
        state.setdefault("chunk_wall", []).append([state["steps_done"], state["wall_s"]])
        save_checkpoint(model, latest, replay=True)
        for b in BUDGETS:  # the selected policy and the last weights of each budget the run passes
            if CONFIG(b).train_steps == state["steps_done"]:
                shutil.copyfile(folder / "best.zip", folder / f"best_{b}.zip")
                shutil.copyfile(latest, folder / f"last_{b}.zip")
                state.setdefault("milestones", {})[b] = {"wall_s": state["wall_s"], **state["best"]}
        atomic_write_text(folder / "state.json", json.dumps(state) + "\n")
        if bar is not None:
            bar.update(chunk)
    if bar is not None:
        bar.close()
    return state


if __name__ == "__main__":  # pragma: no cover - background helper
    import sys

    s, b = int(sys.argv[1]), sys.argv[2]
    out = train_seed(s, CONFIG(b), progress=False)
    print(json.dumps({"seed": s, "steps": out["steps_done"], "best": out["best"], "wall_s": out["wall_s"]}))
