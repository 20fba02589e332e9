"""How far chapter 04's evaluations move between floating-point paths (the bound the cache tests use).

    python benchmarks/float_paths_ch04.py [--budget smoke] [--scenario CA1] [--seed 0] [--agents C_1_1,C_3_2]
                                          [--paths base,mkl-cbwr]

Evaluates shipped agents afresh (``evaluate_grid(..., cache="off")``) in one subprocess per float path and
compares every episode with the shipped evaluation cache (written on the CPU that trained the agents):

* ``base``: this machine as it is;
* ``omp1`` / ``omp2``: ``OMP_NUM_THREADS`` 1 / 2;
* ``aten-default``: ``ATEN_CPU_CAPABILITY=default`` (PyTorch's plainest ATen kernels);
* ``npy-baseline``: ``NPY_DISABLE_CPU_FEATURES`` = every NumPy dispatch target above the baseline;
* ``openblas-prescott``: ``OPENBLAS_CORETYPE=Prescott`` (NumPy/SciPy's BLAS on its oldest x86 kernels);
* ``mkl-cbwr``: ``MKL_CBWR=COMPATIBLE``: PyTorch's MKL sgemm on its CPU-independent code path. This is the
  path that moves the numbers: a policy's matrix products round differently on another CPU's MKL kernels,
  and the difference grows over an episode (the dynamics near an obstacle amplify it);
* ``qp-reference``: the thrust allocator's NumPy reference loop instead of its compiled copy
  (``QPAllocator(compiled=False)``; the shipped caches were written with the reference, before the env
  compiled it). Not an environment variable: the child sets the constructor's default.

Prints, per path: outcome flips, and the largest absolute and relative difference of every continuous column
(vs the cache and vs ``base``). A figure script, not a test: ``tests/test_ch04_pretrained.py`` states the
bound it allows and cites the figures this script printed.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

import numpy as np

PATHS = {
    "base": {},
    "omp1": {"OMP_NUM_THREADS": "1"},
    "omp2": {"OMP_NUM_THREADS": "2"},
    "aten-default": {"ATEN_CPU_CAPABILITY": "default"},
    "npy-baseline": {"NPY_DISABLE_CPU_FEATURES": "X86_V3,X86_V4,AVX512_ICL,AVX512_SPR"},
    "openblas-prescott": {"OPENBLAS_CORETYPE": "Prescott"},
    "mkl-cbwr": {"MKL_CBWR": "COMPATIBLE"},
    "qp-reference": {},
}
NUM = ["steps", "mean_velocity", "min_distance", "min_ttc", "pet", "return"]


def _child(args: argparse.Namespace) -> None:
    from navlab.envs.usv import allocation
    from navlab.experiments import ch04

    if args.path == "qp-reference":  # every QPAllocator the env builds runs the NumPy reference
        allocation.QPAllocator.__init__.__kwdefaults__["compiled"] = False

    agents = args.agents.split(",") if args.agents else None
    kw = dict(progress=False, agents=agents)
    fresh = ch04.evaluate_grid(args.scenario, [args.seed], args.budget, cache="off", **kw)
    cached = ch04.evaluate_grid(args.scenario, [args.seed], args.budget, cache="read", **kw)
    cols = ["name", "outcome"] + NUM
    print(json.dumps({"fresh": fresh[cols].to_dict(orient="list"), "cached": cached[cols].to_dict(orient="list")}))


def _diff(a: dict, b: dict) -> dict:
    out = {"flips": int(sum(x != y for x, y in zip(a["outcome"], b["outcome"]))), "n": len(a["outcome"])}
    for c in NUM:
        x, y = np.asarray(a[c], float), np.asarray(b[c], float)
        d = np.abs(x - y)
        out[c] = (float(np.nanmax(d, initial=0.0)),
                  float(np.nanmax(d / np.maximum(np.abs(y), 1e-9), initial=0.0)))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", default="smoke")
    ap.add_argument("--scenario", default="CA1")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--agents", default="", help="comma-separated grid agents (default: all shipped)")
    ap.add_argument("--paths", default=",".join(PATHS), help="comma-separated float paths (default: all)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--path", default="base", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        _child(args)
        return
    runs = {}
    for name in ["base"] + [p for p in args.paths.split(",") if p != "base"]:
        env = PATHS[name]
        cmd = [sys.executable, __file__, "--child", "--budget", args.budget, "--scenario", args.scenario,
               "--seed", str(args.seed), "--agents", args.agents, "--path", name]
        res = subprocess.run(cmd, env={**os.environ, **env}, capture_output=True, text=True, check=True)
        runs[name] = json.loads(res.stdout.strip().splitlines()[-1])
    cached = runs["base"]["cached"]
    print(f"ch04 {args.scenario} seed {args.seed} at {args.budget}: {len(cached['outcome'])} episodes per path; "
          "max |diff| and max relative diff per column")
    for ref in ("cache", "base"):
        print(f"\n-- vs {ref} --")
        for name, r in runs.items():
            d = _diff(r["fresh"], cached if ref == "cache" else runs["base"]["fresh"])
            cols = "  ".join(f"{c} {d[c][0]:.3g}/{d[c][1]:.2g}" for c in NUM)
            print(f"{name:18s} outcome flips {d['flips']}/{d['n']}  {cols}")
            if ref == "cache" and name in ("base", "mkl-cbwr", "qp-reference"):
                print("\n".join(_per_agent(r["fresh"], cached)))


def _per_agent(a: dict, b: dict) -> list[str]:
    """What a student sees: per agent, the success rate and the means, fresh (a) vs cached (b)."""
    import pandas as pd

    fa, fb = pd.DataFrame(a), pd.DataFrame(b)
    rows = []
    for name in dict.fromkeys(fb["name"]):
        x, y = fa[fa["name"] == name], fb[fb["name"] == name]
        sx, sy = 100 * (x["outcome"] == "target_reached").mean(), 100 * (y["outcome"] == "target_reached").mean()
        means = "  ".join(f"{c} {x[c].mean():.4g} vs {y[c].mean():.4g}" for c in ("min_distance", "return"))
        rows.append(f"  {name:12s} success {sx:5.1f} % vs {sy:5.1f} % (n={len(y)})  {means}")
    return rows


if __name__ == "__main__":
    main()
