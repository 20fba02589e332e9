"""Chapter 01 benchmark: GridWorld speed and tabular training time beside Gymnasium references.

Prints, measured in this one run:
* env steps/s with random actions: GridWorld (Environment 1) vs CartPole-v1 and FrozenLake-v1
  (both as ``gym.make`` gives them, i.e. with Gymnasium's default wrappers, and unwrapped);
* training time of Q-learning and SARSA on Environment 1 (quick-budget episodes), as training
  steps/s beside the same Q-learning code on FrozenLake-v1.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import gymnasium as gym

sys.path.insert(0, str(Path(__file__).parent))
from _common import machine, steps_per_second  # noqa: E402

from navlab.agents.tabular import q_learning, sarsa  # noqa: E402
from navlab.envs import GridWorld  # noqa: E402
from navlab.experiments.ch01 import SETUPS  # noqa: E402
from navlab.paths import data_path  # noqa: E402

N = 100_000


def main() -> None:
    print(f"machine: {machine()}")
    grid = GridWorld.from_file(data_path("maps", "environment_1.txt"))
    rows = {
        "GridWorld environment_1": steps_per_second(grid, N),
        "CartPole-v1 (gym.make)": steps_per_second(gym.make("CartPole-v1"), N),
        "CartPole-v1 (unwrapped)": steps_per_second(gym.make("CartPole-v1").unwrapped, N),
        "FrozenLake-v1 (gym.make)": steps_per_second(gym.make("FrozenLake-v1"), N),
        "FrozenLake-v1 (unwrapped)": steps_per_second(gym.make("FrozenLake-v1").unwrapped, N),
    }
    g = rows["GridWorld environment_1"]
    print(f"\nenv steps/s, random actions, {N} steps, best of 3")
    print(f"{'env':28s} {'steps/s':>12s} {'GridWorld / this':>18s}")
    for name, sps in rows.items():
        print(f"{name:28s} {sps:12,.0f} {g / sps:18.2f}")

    setup = SETUPS["environment_1"]
    episodes = setup.episodes("quick")
    print(f"\ntraining on environment_1, {episodes} episodes (quick budget), seed 0, chapter hyperparameters")
    print(f"{'agent':34s} {'time s':>8s} {'steps':>9s} {'train steps/s':>14s}")
    speeds = {}
    for name, fn, env, kw in (
        ("q_learning on environment_1", q_learning, setup.env(), setup.hyperparameters()),
        ("sarsa on environment_1", sarsa, setup.env(), setup.hyperparameters()),
        ("q_learning on environment_1 (no greedy tracking)", q_learning, setup.env(), setup.hyperparameters()),
        ("q_learning on FrozenLake-v1", q_learning, gym.make("FrozenLake-v1").unwrapped, {"alpha": 0.1, "gamma": 0.99, "epsilon": 0.1}),
    ):
        track = "FrozenLake" not in name and "no greedy" not in name
        t0 = time.perf_counter()
        res = fn(env, episodes=episodes, seed=0, track_greedy=track, **kw)
        dt = time.perf_counter() - t0
        steps = int(res.history["steps"].sum())
        speeds[name] = steps / dt
        print(f"{name[:34]:34s} {dt:8.2f} {steps:9d} {steps / dt:14,.0f}")
    ref = speeds["q_learning on FrozenLake-v1"]
    print("\ntraining steps/s relative to the same Q-learning code on FrozenLake-v1:")
    for name, sps in speeds.items():
        print(f"  {name:52s} {sps / ref:6.2f}x")


if __name__ == "__main__":
    main()
