"""Chapter 03 speed figures, measured in one run and printed (not a timed test).

    python benchmarks/bench_ch03.py [--steps 20000] [--train-steps 4000]

Prints:
* env steps/s of ConnectivityCity in both action modes beside Gymnasium CartPole-v1, as ratios;
* the time of the 62 500-point SINR heat map (500 m × 500 m at 2 m);
* training steps/s of SB3 DQN and A2C (quick hyperparameters; A2C with its 8 parallel envs) on
  ConnectivityCity beside the same algorithms and settings on CartPole-v1, as ratios.
One torch thread; random actions for the env figures.
"""

from __future__ import annotations

import argparse
import platform
import time

import gymnasium as gym
import numpy as np
import torch

from navlab.envs.connectivity_city import ConnectivityCity, default_scene
from navlab.envs.radio import heatmap
from navlab.experiments import ch03


def env_steps_per_s(env: gym.Env, steps: int, seed: int = 0) -> float:
    env.reset(seed=seed)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t0)


def train_steps_per_s(algorithm: str, env_fn, steps: int) -> float:
    model = ch03.build_model(algorithm, env_fn(), "quick", 0, env_fn=env_fn)
    t0 = time.perf_counter()
    model.learn(steps)
    return steps / (time.perf_counter() - t0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=20_000)
    p.add_argument("--train-steps", type=int, default=4_000)
    args = p.parse_args()
    torch.set_num_threads(1)
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}, "
          f"torch {torch.__version__}, 1 thread")

    cart = env_steps_per_s(gym.make("CartPole-v1"), args.steps)
    print(f"\nenv steps/s ({args.steps} random steps)")
    print(f"  CartPole-v1                    {cart:10.0f}   ratio 1.00")
    for mode in ("discrete", "continuous"):
        s = env_steps_per_s(ConnectivityCity(mode), args.steps)
        print(f"  ConnectivityCity {mode:<13} {s:10.0f}   ratio {s / cart:.3f} of CartPole")

    scene = default_scene()
    heatmap(scene, 2.0)  # warm-up
    times = []
    for _ in range(7):
        t0 = time.perf_counter()
        _, _, grid = heatmap(scene, 2.0)
        times.append(time.perf_counter() - t0)
    print(f"\nheat map {grid.size} points (2 m): median {1000 * np.median(times):.1f} ms, "
          f"best {1000 * min(times):.1f} ms over 7 runs")

    print(f"\ntraining steps/s (SB3, quick hyperparameters, {args.train_steps} steps)")
    for algorithm in ch03.ALGORITHMS:
        ours = train_steps_per_s(algorithm, lambda: ch03.make_env(algorithm), args.train_steps)
        ref = train_steps_per_s(algorithm, lambda: gym.make("CartPole-v1"), args.train_steps)
        print(f"  {algorithm}: ConnectivityCity {ours:8.0f}   CartPole-v1 {ref:8.0f}   ratio {ours / ref:.3f}")


if __name__ == "__main__":
    main()
