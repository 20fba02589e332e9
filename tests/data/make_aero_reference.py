"""Record whole episodes of the 2.5D world (chapters 02 and 06) for ``tests/test_aero_fast_paths.py``.

    .venv/bin/python tests/data/make_aero_reference.py     # writes tests/data/aero_reference.npz

The file was written by the code *before* the 2.5D world was sped up (the per-step computation of
commit 91aa3cf); the test replays the same seeds and actions and requires every observation, reward,
flag and info value to be **bit-identical**. Only re-record it after a deliberate change of results.

Recorded (fixed seeds, fixed random actions, resets included):

* ch06 behind SaferSAC's perception wrapper, semantic and U-depth detectors, quick config (Map 2, scale 0.4)
  and the semantic one at full config (scale 1.0, 400 steps): every flat observation (float32), reward,
  terminated/truncated and every info value;
* the raw ch06 env (quick Map 2): a SHA-256 of every raw observation array per step (depth images, labels,
  LiDAR, self, pose), plus the full first frame;
* AeroForest-v0 at ch02's quick config (36 × 64, every observation stored) and full config (180 × 320,
  SHA-256 of each observation, the depth image and the label image); rewards and every info value;
* deterministic actions of the shipped agents ``data/pretrained/ch06/safersac_s0`` (Map 2) and
  ``data/pretrained/ch02/dqn_seed0`` (start 0) along their own flights.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np

OUT = Path(__file__).with_name("aero_reference.npz")

CH06_STEPS = {"quick_semantic": 400, "quick_udepth": 250, "full_semantic": 250, "raw": 250}
CH02_STEPS = {"quick": 450, "full": 120}
AGENT_STEPS = {"ch06": 150, "ch02": 150}


def digest(a: np.ndarray) -> str:
    a = np.ascontiguousarray(a)
    return hashlib.sha256(str(a.dtype).encode() + str(a.shape).encode() + a.tobytes()).hexdigest()


def actions_box(n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, (n, 3)).astype(np.float32)


def _ch06_info(info: dict) -> list[float]:
    t = info["terms"]
    return [info["d_min"], float(info["collision"]), info["d_goal"], float(info["is_success"]), info["path_length"],
            info["shortest"], info["time"], t["R_goal"], t["R_col"], t["R_pose"], t["R_vel"], t["R_yaw"],
            *np.asarray(info["command"], float).tolist()]


def run_ch06(env, n: int, seed: int) -> dict[str, np.ndarray]:
    """``n`` steps of fixed random actions, resetting with seeds ``seed, seed + 1, ...`` on episode end."""
    acts = actions_box(n, seed)
    obs, info = env.reset(seed=seed)
    ep = 1
    rec: dict[str, list] = {"obs": [obs], "reward": [], "flags": [], "info": [], "outcome": [], "reset_info": [
        [info["d_goal"], info["shortest"], info["d_min"]]]}
    for a in acts:
        obs, r, term, trunc, info = env.step(a)
        rec["reward"].append(r)
        rec["flags"].append([term, trunc])
        rec["info"].append(_ch06_info(info))
        rec["outcome"].append(str(info["outcome"]))
        if term or trunc:
            obs, info = env.reset(seed=seed + ep)
            ep += 1
            rec["reset_info"].append([info["d_goal"], info["shortest"], info["d_min"]])
        rec["obs"].append(obs)
    return {"obs": np.array(rec["obs"]), "reward": np.array(rec["reward"], float), "flags": np.array(rec["flags"]),
            "info": np.array(rec["info"], float), "outcome": np.array(rec["outcome"]),
            "reset_info": np.array(rec["reset_info"], float)}


def run_ch06_raw(env, n: int, seed: int) -> dict[str, np.ndarray]:
    acts = actions_box(n, seed)
    obs, _ = env.reset(seed=seed)
    first = {k: v.copy() for k, v in obs.items()}
    ep, hashes, rewards = 1, [[digest(v) for k, v in sorted(obs.items())]], []
    for a in acts:
        obs, r, term, trunc, info = env.step(a)
        rewards.append(r)
        if term or trunc:
            obs, _ = env.reset(seed=seed + ep)
            ep += 1
        hashes.append([digest(v) for k, v in sorted(obs.items())])
    return {"hashes": np.array(hashes), "reward": np.array(rewards, float),
            **{f"first_{k}": v for k, v in first.items()}}


def run_ch02(env, n: int, seed: int, store_obs: bool) -> dict[str, np.ndarray]:
    """Fixed random actions; resets alternate between seeded random starts and fixed starts (``options``)."""
    acts = np.random.default_rng(seed).integers(0, env.action_space.n, n)
    resets = [dict(seed=seed), dict(options={"start": 3}), dict(seed=seed + 7), dict(options={"start": 11})]
    k = 0

    def reset():
        nonlocal k
        o, i = env.reset(**resets[k % len(resets)])
        k += 1
        return o, i

    obs, info = reset()
    obs_l, hashes, rewards, flags, infos, hits = [obs], [], [], [], [], []

    def note(o, i):
        hashes.append([digest(o), digest(env.depth), digest(env._labels)])
        infos.append([float(i["collided"]), i["distance"], i["steps"], *i["position"], i["yaw"]])
        hits.append(i["hit"])

    note(obs, info)
    for a in acts:
        obs, r, term, trunc, info = env.step(int(a))
        rewards.append(r)
        flags.append([term, trunc])
        note(obs, info)
        if term or trunc:
            obs, info = reset()
            note(obs, info)
        obs_l.append(obs)
    out = {"hashes": np.array(hashes), "reward": np.array(rewards, float), "flags": np.array(flags),
           "info": np.array(infos, float), "hit": np.array(hits), "actions": acts}
    if store_obs:
        out["obs"] = np.array(obs_l)
    return out


def agent_rollouts() -> dict[str, np.ndarray]:
    """Deterministic flights of the shipped agents (loaded through their env-parameter check)."""
    from navlab.experiments import ch02, ch06
    from navlab.pretrained import load_pretrained

    out = {}
    spec, cfg = ch06.AGENTS["safersac"], ch06.CONFIG("quick")
    model = load_pretrained("ch06", "safersac_s0", ch06.recorded_env_params(spec, cfg), source="shipped")
    env = ch06_env("semantic")
    obs, _ = env.reset(seed=ch06.EVAL_SEED)
    acts, rewards = [], []
    for _ in range(AGENT_STEPS["ch06"]):
        a = model.predict(obs, deterministic=True)[0]
        acts.append(a)
        obs, r, term, trunc, _ = env.step(a)
        rewards.append(r)
        if term or trunc:
            obs, _ = env.reset()
    out["agent_ch06_actions"], out["agent_ch06_reward"] = np.array(acts), np.array(rewards, float)
    env2 = ch02_env()
    model2 = load_pretrained("ch02", "dqn_seed0", ch02.env_params_for("quick").to_dict(), source="shipped")
    obs, _ = env2.reset(options={"start": 0})
    acts, rewards, k = [], [], 1
    for _ in range(AGENT_STEPS["ch02"]):
        a = int(model2.predict(obs, deterministic=True)[0])
        acts.append(a)
        obs, r, term, trunc, _ = env2.step(a)
        rewards.append(r)
        if term or trunc:
            obs, _ = env2.reset(options={"start": k})
            k += 1
    out["agent_ch02_actions"], out["agent_ch02_reward"] = np.array(acts), np.array(rewards, float)
    return out


def ch06_env(detector: str = "semantic", full: bool = False):
    """SaferSAC's view of Map 2 at ch06's quick (or full) config, as ``navlab.experiments.ch06.make_env`` builds
    it (spelled out so that this file does not follow later changes of the experiment's configs)."""
    from navlab.agents.safersac.observation import SaferSACObservation
    from navlab.envs.aero.ch06 import Ch06Params, SaferSACNavEnv

    return SaferSACObservation(SaferSACNavEnv(ch06_params(full)), detector=detector)


def ch06_params(full: bool = False):
    from navlab.envs.aero.ch06 import Ch06Params

    return Ch06Params(level="map2", scale=1.0 if full else 0.4, max_steps=400 if full else 150, action_box="envelope")


def ch02_env(full: bool = False):
    """AeroForest-v0 at ch02's quick (36 × 64) or full (180 × 320) config."""
    from navlab.envs.aero import AeroForestEnv, AeroForestParams

    return AeroForestEnv(AeroForestParams(width=320, height=180) if full else AeroForestParams())


def record_envs() -> dict[str, np.ndarray]:
    """Everything but the shipped agents' flights."""
    from navlab.envs.aero.ch06 import SaferSACNavEnv

    data: dict[str, np.ndarray] = {}
    runs = {"quick_semantic": lambda: ch06_env("semantic"), "quick_udepth": lambda: ch06_env("udepth"),
            "full_semantic": lambda: ch06_env("semantic", full=True)}
    for i, (name, make) in enumerate(runs.items()):
        for k, v in run_ch06(make(), CH06_STEPS[name], 1000 + 10 * i).items():
            data[f"ch06_{name}_{k}"] = v
    for k, v in run_ch06_raw(SaferSACNavEnv(ch06_params()), CH06_STEPS["raw"], 2000).items():
        data[f"ch06_raw_{k}"] = v
    for budget in ("quick", "full"):
        for k, v in run_ch02(ch02_env(budget == "full"), CH02_STEPS[budget], 3000, store_obs=budget == "quick").items():
            data[f"ch02_{budget}_{k}"] = v
    return data


def record() -> dict[str, np.ndarray]:
    import torch

    torch.set_num_threads(1)
    data = record_envs()
    data.update(agent_rollouts())
    return data


def main() -> None:
    data = record()
    np.savez_compressed(OUT, **data)
    size = OUT.stat().st_size
    print(f"wrote {OUT} ({size / 1024:.0f} KiB): " + ", ".join(f"{k} {v.shape}" for k, v in data.items()))
    assert math.isfinite(size)


if __name__ == "__main__":
    main()
