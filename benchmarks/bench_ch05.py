"""Chapter 05 speed figures, all measured in this run (one torch thread).

    python benchmarks/bench_ch05.py [--steps 5000] [--ddpg-steps 2000]

Prints: env steps/s of ``navlab/RLIBVS-v0`` beside Pendulum-v1; the batched closed-loop rollout
(:func:`navlab.envs.servo.rollout_tracking`, classic IBVS) in vehicle-steps/s; DDPG training steps/s
— the chapter's TwoRateDDPG (300/200, batch 64, OU noise) on RLIBVS beside SB3's own DDPG with the same
network and batch on Pendulum-v1 — and their ratio. The paper's full budget is ~560k DDPG steps per seed:
the last line converts the measured rate into hours per seed.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, steps_per_second  # noqa: E402


def ddpg_rate(model, steps: int) -> float:
    model.learn(min(300, steps))  # warm-up: past learning_starts, buffers allocated
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - t0)


def main() -> None:
    import navlab.envs  # noqa: F401  (registers navlab/RLIBVS-v0)
    from stable_baselines3 import DDPG

    from navlab.agents.ibvs import VehicleIBVS
    from navlab.agents.sb3.ddpg import DDPGConfig, lillicrap_ou_noise, make_ddpg
    from navlab.envs.servo import ServoEnv, ServoParams, rhomboid_path, rollout_tracking

    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--ddpg-steps", type=int, default=2000)
    args = ap.parse_args()
    torch.set_num_threads(1)
    print("machine:", machine())
    servo = steps_per_second(gym.make("navlab/RLIBVS-v0").unwrapped, args.steps)
    pend = steps_per_second(gym.make("Pendulum-v1").unwrapped, args.steps)
    print(f"env steps/s  navlab/RLIBVS-v0: {servo:10.0f}")
    print(f"env steps/s  Pendulum-v1:      {pend:10.0f}")
    p = ServoParams()
    path, stops = rhomboid_path(p)
    b = 10
    t0 = time.perf_counter()
    rollout_tracking(VehicleIBVS(p), path, np.repeat(path[:1], b, axis=0), p, 1.0,
                     [np.random.default_rng(i) for i in range(b)], stops)
    print(f"rhomboid rollout, classic IBVS, batch {b}: {b * len(path) / (time.perf_counter() - t0):10.0f} vehicle-steps/s")
    cfg = DDPGConfig(buffer_size=100_000)
    ours = ddpg_rate(make_ddpg(ServoEnv(), cfg, seed=0), args.ddpg_steps)
    pend_env = gym.make("Pendulum-v1")
    sb3 = DDPG("MlpPolicy", pend_env, learning_rate=1e-3, buffer_size=100_000, batch_size=64, tau=0.001, gamma=0.99,
               action_noise=lillicrap_ou_noise(1), policy_kwargs=dict(net_arch=[300, 200]), seed=0, device="cpu")
    theirs = ddpg_rate(sb3, args.ddpg_steps)
    print(f"DDPG train steps/s  TwoRateDDPG on RLIBVS (foreach Adam): {ours:8.0f}")
    print(f"DDPG train steps/s  SB3 DDPG on Pendulum-v1:              {theirs:8.0f}")
    print(f"ratio SB3-Pendulum / ours-RLIBVS: {theirs / ours:.2f}x")
    print(f"full budget (560k steps) at this rate: {560_000 / ours / 3600:.1f} h per seed on one core")


if __name__ == "__main__":
    main()
