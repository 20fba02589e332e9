"""Chapter 02 speed figures, measured in one run and printed (not a timed test).

    python benchmarks/bench_ch02.py [--frames 2000] [--batch 64] [--steps 3000] [--train-steps 2000]
                                    [--dqn-warmup 1000] [--dqn-steps 800]

Prints, beside Gymnasium's CartPole-v1 steps/s measured in the same run:
* depth frames/s of a 36 × 64 DepthCamera in one forest (aim: ≥ 4 000 on one core);
* frames/s for 64 forests at once through ``render_batch`` (aim: ≥ 20 000);
* LiDAR scans/s (128 rays → 32 sectors over 180°, ch06's sensor);
* AeroForest-v0 env steps/s with random actions (resets, i.e. new forests, included) at ch02's quick config
  (36 × 64 image) and full config (180 × 320);
* SB3 DQN training steps/s on AeroForest-v0 at the quick settings;
* at ch02's full config: the chapter's DQN (``navlab.experiments.ch02.build_model``: CnnPolicy with its small
  CNN, batch 32, buffer 50 000, train every 4 steps) on AeroForest-v0 and the same SB3 DQN on the null env of
  :mod:`null_envs` (same spaces, free steps): ``--dqn-warmup`` steps (the random steps before learning
  starts), then ``--dqn-steps`` timed steps; the null env is timed before and after and the better rate used;
  the ratio **DQN on the ch02 env / SB3 DQN on its null env**.
One torch thread.
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, steps_per_second  # noqa: E402
from null_envs import null_ch02  # noqa: E402

from navlab.envs.aero import AeroForestEnv, DepthCamera, Lidar, forest  # noqa: E402


def best_rate(fn, n: int, repeats: int = 3) -> float:
    best = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = max(best, n / (time.perf_counter() - t0))
    return best


def dqn_rate(env, warmup: int, steps: int) -> float:
    """Training steps/s of ch02's full-config DQN on ``env``: ``warmup`` steps, then ``steps`` timed ones."""
    from navlab.experiments import ch02

    model = ch02.build_model(env, "full", 0)
    model.learning_starts = warmup
    model.learn(warmup)
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    rate = steps / (time.perf_counter() - t0)
    del model
    gc.collect()
    return rate


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=2000)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--train-steps", type=int, default=2000)
    ap.add_argument("--dqn-warmup", type=int, default=1000)
    ap.add_argument("--dqn-steps", type=int, default=800)
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    print(machine() + f", load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    cartpole = steps_per_second(gym.make("CartPole-v1"), 20_000)
    print(f"CartPole-v1 (random actions)          {cartpole:10.0f} steps/s")

    cam = DepthCamera(64, 36, 90, 20)
    world = forest(0)
    rng = np.random.default_rng(0)
    poses = [((rng.uniform(-5, 5), rng.uniform(-5, 5), 3.0), rng.uniform(-np.pi, np.pi)) for _ in range(args.frames)]
    single = best_rate(lambda: [cam.render(world, p, y) for p, y in poses], args.frames)
    print(f"depth 36x64, one forest               {single:10.0f} frames/s  ({single / cartpole:.3f} x CartPole; aim 4 000)")

    worlds = [forest(s) for s in range(args.batch)]
    pos = np.column_stack([rng.uniform(-5, 5, args.batch), rng.uniform(-5, 5, args.batch), np.full(args.batch, 3.0)])
    yaws = rng.uniform(-np.pi, np.pi, args.batch)
    reps = max(1, args.frames // args.batch)
    batched = best_rate(lambda: [cam.render_batch(worlds, pos, yaws, classes=False) for _ in range(reps)],
                        reps * args.batch)
    print(f"depth 36x64, {args.batch} forests batched        {batched:10.0f} frames/s  ({batched / cartpole:.3f} x CartPole; aim 20 000)")

    lidar = Lidar(128, 180, 10, 32)
    scans = best_rate(lambda: [lidar.sectors(lidar.scan(world, p, y)[0]) for p, y in poses], args.frames)
    print(f"LiDAR 128 rays -> 32 sectors          {scans:10.0f} scans/s   ({scans / cartpole:.3f} x CartPole)")

    from navlab.experiments import ch02

    env_rate = steps_per_second(ch02.make_env("quick"), args.steps)
    print(f"AeroForest-v0 quick 36x64 (random)    {env_rate:10.0f} steps/s   ({env_rate / cartpole:.3f} x CartPole)")
    full_rate = steps_per_second(ch02.make_env("full"), max(args.steps // 3, 200))
    print(f"AeroForest-v0 full 180x320 (random)   {full_rate:10.0f} steps/s   ({full_rate / cartpole:.3f} x CartPole)")

    env = ch02.make_env("quick")
    model = ch02.build_model(env, "quick", 0)
    t0 = time.perf_counter()
    model.learn(args.train_steps)
    train_rate = args.train_steps / (time.perf_counter() - t0)
    cp_model = __import__("stable_baselines3").DQN("MlpPolicy", gym.make("CartPole-v1"), learning_starts=1000,
                                                   train_freq=4, batch_size=32, seed=0, device="cpu")
    t0 = time.perf_counter()
    cp_model.learn(args.train_steps)
    cp_rate = args.train_steps / (time.perf_counter() - t0)
    print(f"DQN training, AeroForest (quick)      {train_rate:10.0f} steps/s   ({train_rate / cp_rate:.3f} x DQN MlpPolicy on CartPole: {cp_rate:.0f} steps/s)")
    del model, cp_model

    w, n = args.dqn_warmup, args.dqn_steps
    r_null_1 = dqn_rate(null_ch02("full"), w, n)
    r_env = dqn_rate(ch02.make_env("full"), w, n)
    r_null_2 = dqn_rate(null_ch02("full"), w, n)
    r_null = max(r_null_1, r_null_2)
    print(f"DQN training, full config (1x180x320, batch 32, buffer {ch02.CONFIG.full.buffer_size}): "
          f"AeroForest {r_env:.1f} steps/s, null env {r_null_1:.1f} then {r_null_2:.1f} steps/s "
          f"({w} warm-up + {n} timed steps)")
    print(f"full-config DQN on the ch02 env / SB3 DQN on its null env: {r_env / r_null:.2f}")


if __name__ == "__main__":
    main()
