"""Chapter 04 speed figures, all measured in this run (one torch thread).

    python benchmarks/bench_ch04.py [--steps 5000] [--ppo-steps 8192]

Prints: env steps/s of USVEnv (CA1) with the QP allocation (the chapter's default: the paper's
force/moment action; compiled, and with its NumPy reference loop), with SLSQP (the paper's solver) and with allocation off (direct thruster
commands) beside CartPole-v1; each allocator's time per call; PPO training steps/s on CA1 (QP
allocation) with SB3's PPO defaults (the reproduction setting) and with the kit's earlier tuning,
beside PPO on CartPole-v1 with SB3's defaults; their ratios; and the CPU-minutes one quick / full
agent costs at that rate. Target of issue 4: PPO on CA1 within 2x of PPO on CartPole per step.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import steps_per_second  # noqa: E402


def env_rate(env: gym.Env, steps: int) -> float:
    """Env steps per second with random actions: the benchmarks' shared measure (one repeat here)."""
    return steps_per_second(env, steps, repeats=1)


def allocator_call_time(calls: int, solver: str = "slsqp") -> float:
    """Seconds per call of ``solver``: "slsqp", "qp" (compiled, the env's) or "qp-reference" (NumPy)."""
    from navlab.envs.usv import ThrustAllocator
    from navlab.envs.usv.allocation import QPAllocator

    rng = np.random.default_rng(0)
    alloc = ThrustAllocator() if solver == "slsqp" else QPAllocator(compiled=solver == "qp")
    alloc.allocate(np.zeros(3))  # numba's first call loads (or compiles) the compiled copy
    tau = np.zeros(3)
    t0 = time.perf_counter()
    for _ in range(calls):
        tau = 0.9 * tau + 0.1 * rng.uniform([-200, -150, -300], [400, 150, 300])  # a smooth command
        alloc.allocate(tau)
    return (time.perf_counter() - t0) / calls


def ppo_rate(env: gym.Env, steps: int, ppo: str = "sb3_defaults") -> float:
    from navlab.experiments.ch04 import build_ppo

    model = build_ppo(env, seed=0, ppo=ppo)
    t0 = time.perf_counter()
    model.learn(steps)
    return steps / (time.perf_counter() - t0)


def main() -> None:
    from navlab.envs.usv import USVEnv, USVParams

    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--ppo-steps", type=int, default=8192)
    args = ap.parse_args()
    torch.set_num_threads(1)
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}, torch threads 1")
    qp = env_rate(USVEnv(USVParams(scenario="CA1", allocation="qp")), args.steps)
    ref_env = USVEnv(USVParams(scenario="CA1", allocation="qp"))
    ref_env.allocator.compiled = False
    qp_ref = env_rate(ref_env, args.steps)
    direct = env_rate(USVEnv(USVParams(scenario="CA1", allocation="direct")), args.steps)
    slsqp = env_rate(USVEnv(USVParams(scenario="CA1", allocation="slsqp")), max(args.steps // 5, 200))
    cart = env_rate(gym.make("CartPole-v1"), args.steps * 4)
    per_call = allocator_call_time(500)
    per_call_qp = allocator_call_time(500, "qp")
    per_call_ref = allocator_call_time(500, "qp-reference")
    print(f"env steps/s  CA1 QP allocation (default): {qp:10.0f}")
    print(f"env steps/s  CA1 QP, NumPy reference:     {qp_ref:10.0f}")
    print(f"env steps/s  CA1 allocation off (direct): {direct:10.0f}")
    print(f"env steps/s  CA1 SLSQP allocation:        {slsqp:10.0f}")
    print(f"env steps/s  CartPole-v1:                 {cart:10.0f}")
    print(f"allocator per call: SLSQP {per_call * 1e3:.3f} ms, QP {per_call_qp * 1e3:.3f} ms "
          f"(its NumPy reference {per_call_ref * 1e3:.3f} ms)")
    print(f"ratio CartPole / CA1-QP env steps: {cart / qp:.1f}x;  CA1-QP / CA1-SLSQP: {qp / slsqp:.1f}x")
    ppo_ca1 = ppo_rate(USVEnv(USVParams(scenario="CA1", allocation="qp")), args.ppo_steps)
    ppo_tuned = ppo_rate(USVEnv(USVParams(scenario="CA1", allocation="qp")), args.ppo_steps, "tuned")
    ppo_cart = ppo_rate(gym.make("CartPole-v1"), args.ppo_steps)
    print(f"PPO train steps/s  CA1 (QP, SB3 defaults):   {ppo_ca1:8.0f}")
    print(f"PPO train steps/s  CA1 (QP, tuned setting):  {ppo_tuned:8.0f}")
    print(f"PPO train steps/s  CartPole-v1 (SB3 defaults): {ppo_cart:6.0f}")
    ratio = ppo_cart / ppo_ca1
    print(f"ratio PPO CartPole / PPO CA1: {ratio:.2f}x  (target <= 2x: {'met' if ratio <= 2 else 'NOT met'})")
    print(f"training only, at this rate: quick agent (40 000 steps) {40_000 / ppo_ca1 / 60:.1f} min, "
          f"full agent (240 000 steps) {240_000 / ppo_ca1 / 60:.1f} min")


if __name__ == "__main__":
    main()
