"""Chapter 06 speed figures, all measured in this run (one torch thread).

    python benchmarks/bench_ch06.py [--steps 600] [--warmup 200]
    python benchmarks/bench_ch06.py --full-agent [--steps 400] [--warmup 300]   # paper-scale ratio and time estimate

Prints, in the same process and run:

* env steps/s with random actions of the raw ch06 env (quick Map 2), of the env behind SaferSAC's perception
  wrapper (semantic and U-depth detectors) at the quick config, and the semantic one at the full config (Map 2
  at scale 1.0), beside CartPole-v1;
* SB3 SAC training steps/s (after ``--warmup`` random steps, one gradient step per env step) on Pendulum-v1,
  on the null env of :mod:`null_envs` (the SaferSAC-wrapped env's spaces, free steps), plain SB3 SAC on the
  ch06 env (quick config, base action box) and SaferSAC (FPER + AASP) on the ch06 env, all with the quick
  config's networks (``ObstacleSetExtractor``, 64 × 64), batch and buffer;
* the ratio **SaferSAC on the ch06 env / SB3 SAC on the null env** (the share of SaferSAC's training time spent
  learning rather than simulating and perceiving), and SaferSAC / SAC on ch06, SaferSAC / SAC on Pendulum.

``--full-agent`` instead works at ``CONFIG("full")`` (map scale 1.0, 256 × 256 nets, batch 256, buffer 200k):

* the line ``full-config SaferSAC / SB3 SAC on the null env: <ratio>``: ``--warmup`` random steps, then
  ``--steps`` timed update steps, for SB3 SAC on the null env, SaferSAC on Map 2, SB3 SAC on the null env again
  (the better of the two SAC rates is used, so a noisy machine does not flatter the ratio);
* a short piece of the paper-scale training loop for SaferSAC, SAC and TD3 on the advanced level (random
  steps, update steps, deterministic evaluation steps on Map 2), each rate and the estimate for one 220k-step
  agent (3 × 10k random steps + 190k update steps + 200 evaluation tasks per map, ≤ 400 steps each) and for
  the full set of 33 agents.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import gymnasium as gym
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import steps_per_second  # noqa: E402
from null_envs import null_ch06  # noqa: E402


def env_rate(env: gym.Env, steps: int, repeats: int = 1) -> float:
    """Env steps per second with random actions: the benchmarks' shared measure."""
    return steps_per_second(env, steps, repeats=repeats)


def train_rate(model, steps: int, warmup: int) -> float:
    """Training steps/s: ``warmup`` steps (random actions below ``learning_starts``), then ``steps`` timed ones."""
    model.learn(warmup)
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - t0)


def sac_on_null(cfg, warmup: int, seed: int = 0):
    """Plain SB3 SAC on the null env with the chapter's networks, extractor, batch, buffer and optimiser."""
    from stable_baselines3 import SAC

    from navlab.agents.safersac.extractor import ObstacleSetExtractor

    budget = "full" if cfg.scale == 1.0 else "quick"
    return SAC("MlpPolicy", null_ch06(budget), learning_rate=cfg.learning_rate, gamma=cfg.gamma,
               buffer_size=cfg.buffer_size, batch_size=cfg.batch_size, learning_starts=warmup, seed=seed,
               device="cpu", verbose=0,
               policy_kwargs=dict(features_extractor_class=ObstacleSetExtractor, net_arch=list(cfg.net_arch)))


def safersac_on_map2(cfg, warmup: int, seed: int = 0):
    from navlab.experiments import ch06 as exp

    model = exp.build_model(exp.AGENTS["safersac"], exp.make_env(exp.AGENTS["safersac"], cfg, "map2"), cfg, seed)
    model.learning_starts = warmup
    return model


def full_ratio(steps: int, warmup: int) -> None:
    """SaferSAC on the ch06 env / SB3 SAC on the null env at CONFIG("full"), SAC timed before and after."""
    from navlab.experiments import ch06 as exp

    cfg = exp.CONFIG("full")
    r_null_1 = train_rate(sac_on_null(cfg, warmup), steps, warmup)
    r_ssac = train_rate(safersac_on_map2(cfg, warmup), steps, warmup)
    r_null_2 = train_rate(sac_on_null(cfg, warmup), steps, warmup)
    r_null = max(r_null_1, r_null_2)
    print(f"SB3 SAC on the null env, full config: {r_null_1:.1f} then {r_null_2:.1f} steps/s (best {r_null:.1f}); "
          f"SaferSAC on Map 2, full config: {r_ssac:.1f} steps/s ({warmup} warm-up + {steps} timed update steps)")
    print(f"full-config SaferSAC / SB3 SAC on the null env: {r_ssac / r_null:.2f}")


def full_agent_estimate(steps: int, warmup: int, eval_steps: int = 300) -> None:
    """Time the paper-scale training loop briefly and extrapolate to one 220k-step agent and the full set."""
    from navlab.experiments import ch06 as exp

    cfg = exp.CONFIG("full")
    n_random = len(cfg.stage_steps) * cfg.random_steps
    n_update = sum(cfg.stage_steps) - n_random
    per_agent: dict[str, dict[str, tuple[float, float]]] = {"wall": {}, "cpu": {}}
    for name in ("safersac", "sac", "td3"):
        spec = exp.AGENTS[name]
        env = exp.make_env(spec, cfg, "advanced")
        model = exp.build_model(spec, env, cfg, 0)
        model.learning_starts = warmup

        def timed(fn, n):  # (wall rate, CPU rate): the CPU rate is what one free core would give
            w, c = time.perf_counter(), time.process_time()
            fn()
            return n / (time.perf_counter() - w), n / max(time.process_time() - c, 1e-9)
        r_random = timed(lambda: model.learn(warmup), warmup)
        r_update = timed(lambda: model.learn(steps, reset_num_timesteps=False), steps)
        ev = exp.make_env(spec, cfg, "map2")
        state = {"obs": ev.reset(seed=exp.EVAL_SEED)[0]}

        def fly():
            for _ in range(eval_steps):
                state["obs"], _, term, trunc, _ = ev.step(model.predict(state["obs"], deterministic=True)[0])
                if term or trunc:
                    state["obs"] = ev.reset()[0]
        r_eval = timed(fly, eval_steps)
        maps = 3 if name in exp.TABLE1_AGENTS else 1
        for j, kind in enumerate(("wall", "cpu")):
            train_s = n_random / r_random[j] + n_update / r_update[j]
            eval_s = cfg.eval_episodes * cfg.max_steps / r_eval[j]  # one map, upper bound: every task to max_steps
            per_agent[kind][name] = (train_s, eval_s)
            print(f"{name:9s} full config ({kind:4s}): random {r_random[j]:7.1f} steps/s, updates {r_update[j]:6.1f} "
                  f"steps/s, eval {r_eval[j]:6.1f} steps/s -> one agent {train_s / 3600:.2f} h training "
                  f"+ <= {maps * eval_s / 60:.1f} min evaluation ({maps} map{'s' if maps > 1 else ''})")
    # the full set: 3 seeds of SaferSAC, SAC, TD3 (3 maps each) and of the 8 ablation/θ agents (SaferSAC variants, Map 2)
    for kind, agents in per_agent.items():
        table1 = sum(t + 3 * e for t, e in agents.values())
        variant = sum(agents["safersac"])
        total = 3 * (table1 + 8 * variant)
        print(f"full set from {kind} rates (11 agents x 3 seeds): {total / 3600:.1f} h in one process; "
              f"about {total / 7200:.1f} h with --n-jobs 2 on 2 otherwise idle cores")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=None, help="timed training steps (600; 400 with --full-agent)")
    ap.add_argument("--warmup", type=int, default=None, help="warm-up steps (200; 300 with --full-agent)")
    ap.add_argument("--full-agent", action="store_true", help="the paper-scale ratio and time estimate")
    args = ap.parse_args()
    torch.set_num_threads(1)
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"machine: {platform.platform()}, {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"torch threads 1, load average {load}")
    if args.full_agent:
        steps, warmup = args.steps or 400, args.warmup or 300
        full_ratio(steps, warmup)
        full_agent_estimate(steps, warmup)
        return
    steps, warmup = args.steps or 600, args.warmup or 200
    from stable_baselines3 import SAC

    from navlab.envs.aero.ch06 import Ch06Params, SaferSACNavEnv
    from navlab.experiments import ch06 as exp

    cfg = exp.CONFIG("quick")
    n = steps * 3
    rates = {
        "CartPole-v1 env": env_rate(gym.make("CartPole-v1"), n),
        "ch06 raw env (quick Map 2)": env_rate(SaferSACNavEnv(Ch06Params(level="map2", scale=cfg.scale)), n, 2),
        "ch06 + semantic perception": env_rate(exp.make_env(exp.AGENTS["safersac"], cfg, "map2"), n, 2),
        "ch06 + U-depth perception (w/o SI)": env_rate(exp.make_env(exp.AGENTS["safersac_wo_si"], cfg, "map2"), n, 2),
        "ch06 + semantic perception (full Map 2)": env_rate(exp.make_env(exp.AGENTS["safersac"], exp.CONFIG("full"),
                                                                         "map2"), n, 2),
    }
    for k, v in rates.items():
        print(f"{k:40s} {v:10.1f} steps/s")
    kw = dict(learning_starts=warmup, batch_size=cfg.batch_size, buffer_size=cfg.buffer_size, seed=0, device="cpu")
    pend = SAC("MlpPolicy", gym.make("Pendulum-v1"), policy_kwargs=dict(net_arch=list(cfg.net_arch)), **kw)
    r_pend = train_rate(pend, steps, warmup)
    r_null_1 = train_rate(sac_on_null(cfg, warmup), steps, warmup)
    sac = exp.build_model(exp.AGENTS["sac"], exp.make_env(exp.AGENTS["sac"], cfg, "map2"), cfg, 0)
    sac.learning_starts = warmup
    r_sac = train_rate(sac, steps, warmup)
    r_ssac = train_rate(safersac_on_map2(cfg, warmup), steps, warmup)
    r_null_2 = train_rate(sac_on_null(cfg, warmup), steps, warmup)
    r_null = max(r_null_1, r_null_2)
    print(f"{'SB3 SAC on Pendulum-v1 (training)':40s} {r_pend:10.1f} steps/s")
    print(f"{'SB3 SAC on the null env (training)':40s} {r_null:10.1f} steps/s  (best of {r_null_1:.1f}, {r_null_2:.1f})")
    print(f"{'SB3 SAC on ch06 (training)':40s} {r_sac:10.1f} steps/s")
    print(f"{'SaferSAC on ch06 (training)':40s} {r_ssac:10.1f} steps/s")
    print(f"quick-config SaferSAC on the ch06 env / SB3 SAC on the null env: {r_ssac / r_null:.2f}")
    print(f"ratio SaferSAC / SAC on ch06: {r_ssac / r_sac:.2f};  SaferSAC / SAC on Pendulum: {r_ssac / r_pend:.2f}")
    full = sum(exp.CONFIG("full").stage_steps)
    quick = sum(cfg.stage_steps)
    print(f"at this rate one SaferSAC agent takes {quick / r_ssac / 60:.1f} min at quick ({quick} steps), "
          f"{full / r_ssac / 3600:.1f} h at full ({full} steps; full uses 256-unit nets, so longer)")


if __name__ == "__main__":
    main()
