"""Chapter 06 speed figures, all measured in this run (one torch thread).

    python benchmarks/bench_ch06.py [--steps 600] [--warmup 200]

Prints, in the same process and run:

* env steps/s of the raw ch06 env (quick Map 2), of the env behind SaferSAC's perception wrapper (semantic and
  U-depth detectors), beside CartPole-v1;
* SB3 SAC training steps/s (after ``--warmup`` random steps, one gradient step per env step) on Pendulum-v1,
  plain SB3 SAC on the ch06 env (quick config, base action box) and SaferSAC (FPER + AASP) on the same env;
* the ratios SaferSAC / SAC(ch06) and SaferSAC / SAC(Pendulum).
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import gymnasium as gym
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import steps_per_second  # noqa: E402


def env_rate(env: gym.Env, steps: int) -> float:
    """Env steps per second with random actions: the benchmarks' shared measure (one repeat here)."""
    return steps_per_second(env, steps, repeats=1)


def train_rate(model, steps: int, warmup: int) -> float:
    model.learn(warmup)
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=600)
    ap.add_argument("--warmup", type=int, default=200)
    args = ap.parse_args()
    torch.set_num_threads(1)
    from stable_baselines3 import SAC

    from navlab.envs.aero.ch06 import Ch06Params, SaferSACNavEnv
    from navlab.agents.safersac.observation import SaferSACObservation
    from navlab.experiments import ch06 as exp

    cfg = exp.CONFIG("quick")
    print(f"machine: {platform.platform()}, {platform.processor() or platform.machine()}, torch threads 1")
    n = args.steps * 2
    rates = {
        "CartPole-v1 env": env_rate(gym.make("CartPole-v1"), n),
        "ch06 raw env (quick Map 2)": env_rate(SaferSACNavEnv(Ch06Params(level="map2", scale=cfg.scale)), n),
        "ch06 + semantic perception": env_rate(exp.make_env(exp.AGENTS["safersac"], cfg, "map2"), n),
        "ch06 + U-depth perception (w/o SI)": env_rate(exp.make_env(exp.AGENTS["safersac_wo_si"], cfg, "map2"), n),
    }
    for k, v in rates.items():
        print(f"{k:40s} {v:10.1f} steps/s")
    kw = dict(learning_starts=args.warmup, batch_size=cfg.batch_size, buffer_size=cfg.buffer_size, seed=0, device="cpu")
    pend = SAC("MlpPolicy", gym.make("Pendulum-v1"), policy_kwargs=dict(net_arch=list(cfg.net_arch)), **kw)
    r_pend = train_rate(pend, args.steps, args.warmup)
    sac = exp.build_model(exp.AGENTS["sac"], exp.make_env(exp.AGENTS["sac"], cfg, "map2"), cfg, 0)
    r_sac = train_rate(sac, args.steps, args.warmup)
    ssac = exp.build_model(exp.AGENTS["safersac"], exp.make_env(exp.AGENTS["safersac"], cfg, "map2"), cfg, 0)
    r_ssac = train_rate(ssac, args.steps, args.warmup)
    print(f"{'SB3 SAC on Pendulum-v1 (training)':40s} {r_pend:10.1f} steps/s")
    print(f"{'SB3 SAC on ch06 (training)':40s} {r_sac:10.1f} steps/s")
    print(f"{'SaferSAC on ch06 (training)':40s} {r_ssac:10.1f} steps/s")
    print(f"ratio SaferSAC / SAC on ch06: {r_ssac / r_sac:.2f};  SaferSAC / SAC on Pendulum: {r_ssac / r_pend:.2f}")
    full = sum(exp.CONFIG("full").stage_steps)
    quick = sum(cfg.stage_steps)
    print(f"at this rate one SaferSAC agent takes {quick / r_ssac / 60:.1f} min at quick ({quick} steps), "
          f"{full / r_ssac / 3600:.1f} h at full ({full} steps; full uses 256-unit nets, so longer)")


if __name__ == "__main__":
    main()
