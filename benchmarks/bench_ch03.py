"""Chapter 03 speed figures, all measured in this run (one torch thread) and printed (not a timed test).

    python benchmarks/bench_ch03.py [--steps 20000] [--points 200000] [--train-steps 4000] [--no-train]

Prints:
* env steps/s of ConnectivityCity in both action modes beside Gymnasium CartPole-v1, each made with
  ``gymnasium.make`` (the same wrappers on both) and unwrapped, as ratios (issue 12's target: a step at
  >= 0.3x CartPole's steps/s); random actions, resets included, best of 3 repeats;
* the batched SINR path (``navlab.envs.radio.radio_map``) in points/s on random points at the UAV
  altitude (target >= 1M points/s) and the per-point path (``PreparedScene.sinr_point``) in µs/point;
* the 62 500-point heat map (500 m × 500 m at 2 m);
* training steps/s of SB3 DQN and A2C (quick hyperparameters; A2C with its 8 parallel envs) on
  ConnectivityCity beside the same algorithms and settings on CartPole-v1, as ratios.

Every figure is given twice: per wall-clock second and per CPU second of this process
(``time.process_time``). On a machine that other jobs load, the wall figures show what you get, the
CPU figures what one core delivers; the ratios to CartPole are measured side by side either way.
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
from _common import machine  # noqa: E402

import navlab.envs  # noqa: E402,F401  (registers navlab/ConnectivityCity-v0)
from navlab.envs.connectivity_city import default_scene  # noqa: E402
from navlab.envs.radio import heatmap, prepare, radio_map  # noqa: E402
from navlab.experiments import ch03  # noqa: E402


def env_rates(env: gym.Env, steps: int, seed: int = 0, repeats: int = 3) -> tuple[float, float]:
    """(steps per wall second, steps per CPU second), best of ``repeats``; random actions, resets included."""
    best_wall = best_cpu = 0.0
    for r in range(repeats):
        env.action_space.seed(seed + r)
        actions = [env.action_space.sample() for _ in range(steps)]
        env.reset(seed=seed + r)
        t0, c0 = time.perf_counter(), time.process_time()
        for a in actions:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        best_wall = max(best_wall, steps / (time.perf_counter() - t0))
        best_cpu = max(best_cpu, steps / max(time.process_time() - c0, 1e-9))
    return best_wall, best_cpu


def timed(fn, repeats: int = 5) -> tuple[float, float]:
    """(best wall seconds, best CPU seconds) of ``fn()``."""
    wall = cpu = float("inf")
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return wall, cpu


def train_steps_per_s(algorithm: str, env_fn, steps: int) -> float:
    model = ch03.build_model(algorithm, env_fn(), ch03.CONFIG.quick, 0, env_fn=env_fn)
    t0 = time.perf_counter()
    model.learn(steps)
    return steps / (time.perf_counter() - t0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=20_000)
    p.add_argument("--points", type=int, default=200_000)
    p.add_argument("--train-steps", type=int, default=4_000)
    p.add_argument("--no-train", action="store_true", help="skip the training figures")
    args = p.parse_args()
    torch.set_num_threads(1)
    print(f"machine: {machine()}")

    print(f"\nenv steps/s ({args.steps} random steps, best of 3; wall | CPU)")
    for how in ("gymnasium.make", "unwrapped"):
        def make(env_id: str, how: str = how) -> gym.Env:
            env = gym.make(env_id)
            return env if how == "gymnasium.make" else env.unwrapped
        cart_w, cart_c = env_rates(make("CartPole-v1"), args.steps)
        print(f"  [{how}] CartPole-v1                     {cart_w:9.0f} | {cart_c:9.0f}   ratio 1.00")
        for env_id in ("navlab/ConnectivityCity-v0", "navlab/ConnectivityCityContinuous-v0"):
            w, c = env_rates(make(env_id), args.steps)
            print(f"  [{how}] {env_id.split('/')[1]:<32} {w:9.0f} | {c:9.0f}   ratio {w / cart_w:.3f} | {c / cart_c:.3f}"
                  " of CartPole")

    scene = default_scene()
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(0, 500, args.points), rng.uniform(0, 500, args.points),
                           np.full(args.points, scene.uav_height)])
    radio_map(pts[:1000], scene)  # warm-up
    wall, cpu = timed(lambda: radio_map(pts, scene))
    print(f"\nbatched SINR (radio_map), {args.points} random points at {scene.uav_height:g} m, best of 5: "
          f"{args.points / wall:,.0f} points/s wall | {args.points / cpu:,.0f} points/s CPU (target >= 1,000,000)")
    prep = prepare(scene)
    few = pts[:20_000].tolist()
    wall, cpu = timed(lambda: [prep.sinr_point(x, y, z) for x, y, z in few], repeats=3)
    print(f"per-point SINR (PreparedScene.sinr_point): {1e6 * wall / len(few):.2f} µs/point wall | "
          f"{1e6 * cpu / len(few):.2f} µs/point CPU")
    wall, cpu = timed(lambda: heatmap(scene, 2.0))
    print(f"heat map 62500 points (2 m): {1000 * wall:.1f} ms wall | {1000 * cpu:.1f} ms CPU (best of 5)")

    if args.no_train:
        return
    print(f"\ntraining steps/s (SB3, quick hyperparameters, {args.train_steps} steps, wall)")
    for algorithm in ch03.ALGORITHMS:
        ours = train_steps_per_s(algorithm, lambda: ch03.make_env(algorithm), args.train_steps)
        ref = train_steps_per_s(algorithm, lambda: gym.make("CartPole-v1"), args.train_steps)
        print(f"  {algorithm}: ConnectivityCity {ours:8.0f}   CartPole-v1 {ref:8.0f}   ratio {ours / ref:.3f}")


if __name__ == "__main__":
    main()
