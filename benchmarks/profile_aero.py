"""Where a step of the 2.5D world spends its time: cProfile of the ch06 and ch02 envs with random actions.

    python benchmarks/profile_aero.py [--steps 1500] [--top 12] [--which ch06_semantic,ch06_udepth,ch06_full,ch02_quick,ch02_full]

For each env: steps/s without the profiler, then the top functions by own time (``tottime``) and by
cumulative time, as percentages of the profiled total. One torch thread; prints only.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, steps_per_second  # noqa: E402


def envs():
    from navlab.experiments import ch02, ch06

    q, f = ch06.CONFIG("quick"), ch06.CONFIG("full")
    return {
        "ch06_semantic": lambda: ch06.make_env(ch06.AGENTS["safersac"], q, "map2"),
        "ch06_udepth": lambda: ch06.make_env(ch06.AGENTS["safersac_wo_si"], q, "map2"),
        "ch06_full": lambda: ch06.make_env(ch06.AGENTS["safersac"], f, "map2"),
        "ch02_quick": lambda: ch02.make_env("quick"),
        "ch02_full": lambda: ch02.make_env("full"),
    }


def run(env, n: int) -> None:
    env.action_space.seed(0)
    env.reset(seed=0)
    for _ in range(n):
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            env.reset()


def report(name: str, env, n: int, top: int) -> None:
    rate = steps_per_second(env, n, repeats=2)
    prof = cProfile.Profile()
    prof.enable()
    run(env, n)
    prof.disable()
    st = pstats.Stats(prof)
    total = st.total_tt
    rows = []
    for (file, line, fn), (cc, nc, tt, ct, _) in st.stats.items():
        where = f"{Path(file).name}:{line}({fn})" if line else fn
        rows.append((where, nc, tt, ct))
    print(f"\n== {name}: {rate:.0f} steps/s unprofiled; profiled {n} steps in {total:.2f} s ==")
    print(f"{'own %':>6} {'cum %':>6} {'calls/step':>10}  function")
    for where, nc, tt, ct in sorted(rows, key=lambda r: -r[2])[:top]:
        print(f"{100 * tt / total:6.1f} {100 * ct / total:6.1f} {nc / n:10.1f}  {where}")
    print("-- by cumulative time --")
    for where, nc, tt, ct in sorted(rows, key=lambda r: -r[3])[:top]:
        print(f"{100 * tt / total:6.1f} {100 * ct / total:6.1f} {nc / n:10.1f}  {where}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--top", type=int, default=12)
    ap.add_argument("--which", default="ch06_semantic,ch06_udepth,ch06_full,ch02_quick,ch02_full")
    args = ap.parse_args()
    import torch

    torch.set_num_threads(1)
    print(machine())
    makers = envs()
    for name in args.which.split(","):
        n = args.steps if "full" not in name else max(args.steps // 3, 100)
        report(name, makers[name](), n, args.top)


if __name__ == "__main__":
    main()
