"""Chapter 06: SaferSAC (study 000) against SAC and TD3 in the 2.5D world; ablations and the θ_obs sweep.

Pipeline, top to bottom:

1. :data:`AGENTS` names every agent the paper compares: SaferSAC (depth-semantic perception + FPER +
   AASP/ray mapping, θ_obs = 8 m), SB3 ``SAC`` and ``TD3`` (uniform replay, the fixed action box, the same
   perception and curriculum), the three ablations (w/o SI: U-depth detector; w/o FPER: standard PER;
   w/o AASP) and SaferSAC at θ_obs ∈ {5, 6, 7, 9, 10} m (θ_obs sets both AASP's threshold and the obstacle
   buffer's).
2. :func:`train_agent` runs the curriculum elementary → intermediate → advanced (:data:`CONFIG`: one
   :class:`Ch06Config` per budget; at full 120k + 50k + 50k steps), each stage opening with ``random_steps``
   uniform actions and no updates (the paper's 10k), Adam, lr 3e-4, γ 0.99; it records the actor loss after
   every update and stores its smoothness statistic plus a binned curve (:func:`compact_history`, at most 400
   rows per history).
3. :func:`evaluate` flies fixed tasks (``reset(seed=EVAL_SEED + k)``: the same goals and start yaws for
   every agent) on the validation maps and returns one row per episode; :func:`summarise` gives ACR, SR, CR,
   NT and SPL (``navlab.metrics.spl``) per agent and map.
4. :func:`run` builds Tables 1-3 beside the paper's; Table 2 and 3 go through the sweep engine
   (:data:`SWEEP`, ``navlab sweep ch06``); :func:`claims` judges the paper's findings with
   :mod:`navlab.claims`.
5. :func:`train` (``navlab train ch06``) writes every agent through :mod:`navlab.pretrained`; with ``--ship`` it
   ships a matching user-trained agent instead of training again (:func:`ship_user_agent`).

``quick`` shrinks the maps to 0.4 of the paper's size at the same obstacle density (106 m square, goals on
the boundary of ±48 m) and trains 4k + 1.5k + 1.5k steps: enough to run everything on a laptop, far from the
paper's 220k.

The chapter's code, by job (this module re-exports every public name, so ``ch06.X`` reads as before):
:mod:`~navlab.experiments.ch06_config` (agents, :class:`Ch06Config` / :data:`CONFIG`, envs, models),
:mod:`~navlab.experiments.ch06_train` (training, histories, the store), :mod:`~navlab.experiments.ch06_eval`
(evaluation and metrics), :mod:`~navlab.experiments.ch06_claims` (claims); here: the sweep, :func:`run`,
:data:`EXPERIMENT` and the ``compact-records`` command. :func:`run`, :func:`train` and :func:`sweep_run_one`
resolve the config once (``CONFIG(budget)``, or a ``cfg`` a test builds with
``dataclasses.replace(CONFIG.smoke, ...)``) and pass the object down.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any, Mapping, Sequence

import pandas as pd

from navlab.envs.aero.ch06 import CURRICULUM, VALIDATION
from navlab.experiments.base import Experiment, ExperimentResult
from navlab.experiments.ch06_claims import (CLAIM_ABLATION, CLAIM_NT, CLAIM_SMOOTH, CLAIM_SR, CLAIM_THETA, claims,
                                            nt_common_ratios, paper_success_rates, sr_greater)
from navlab.experiments.ch06_config import (AGENTS, CHAPTER, CONFIG, EVAL_SEED, MAP_LABELS, STUDY, TABLE1_AGENTS,
                                            TABLE2_AGENTS, TABLE3_AGENTS, THETAS, AgentSpec, Ch06Config, _table_agents,
                                            aasp_config, ablation_seeds, agent_key, agents_for_seed, build_model,
                                            default_seeds, env_params_for, file_name, make_env, model_class,
                                            recorded_env_params, resolve_config)
from navlab.experiments.ch06_eval import agent_quality, evaluate, quality_floor, seed_spread, summarise, with_paper
from navlab.experiments.ch06_train import (HISTORY_POINTS, available_agent, compact_history, compact_records,
                                           get_agent, record_roughness, roughness, ship_user_agent, train,
                                           train_agent, train_run_dir)
from navlab.pretrained import training_allowed
from navlab.sweep import Sweep, SweepRun, load_results, run_sweep

__all__ = [
    "STUDY", "CHAPTER", "EVAL_SEED", "MAP_LABELS", "THETAS", "AgentSpec", "AGENTS", "TABLE1_AGENTS", "TABLE2_AGENTS",
    "TABLE3_AGENTS", "Ch06Config", "CONFIG", "resolve_config", "default_seeds", "ablation_seeds", "agents_for_seed",
    "env_params_for", "make_env", "recorded_env_params", "aasp_config", "build_model", "model_class", "file_name",
    "agent_key", "CURRICULUM", "VALIDATION", "train_run_dir", "train_agent", "HISTORY_POINTS", "roughness",
    "compact_history", "record_roughness", "compact_records", "get_agent", "available_agent", "ship_user_agent",
    "train", "evaluate", "summarise", "with_paper", "quality_floor", "agent_quality", "seed_spread", "CLAIM_SR",
    "CLAIM_ABLATION", "CLAIM_THETA", "CLAIM_SMOOTH", "CLAIM_NT", "paper_success_rates", "sr_greater",
    "nt_common_ratios", "claims", "sweep_runs", "sweep_run_one", "sweep_summarise", "SWEEP", "run", "EXPERIMENT",
    "main",
]


# ---------------------------------------------------------------------------------------------- sweep
def sweep_runs(budget: str, seeds: Sequence[int], options: Mapping[str, str] | None = None,
               cfg: Ch06Config | None = None) -> list[SweepRun]:
    """Every agent of Tables 1-3 per seed (:func:`agents_for_seed`), or the ``agents`` option's subset.

    ``navlab sweep ch06 --budget full --seeds 0-2 --n-jobs 2`` enumerates the full set: 11 agents × 3 seeds.
    Each run trains its agent into the store if it is missing (:func:`get_agent`) and evaluates it;
    finished runs are skipped on a rerun (one JSON result per run), and an agent trained by a run that
    died during evaluation is loaded, not retrained. A run's parameters are ``agent``, ``seed``, ``budget`` (and
    ``ship``); a ``cfg`` other than ``CONFIG(budget)`` (a test's small config) travels as ``config``
    (:meth:`Ch06Config.to_params`), so a worker process trains on it too.
    """
    names = _table_agents()
    which = (options or {}).get("agents")
    if which:
        unknown = sorted(set(which.split(",")) - set(names))
        if unknown:
            raise ValueError(f"unknown agents {unknown}; choose from {', '.join(names)}")
        chosen = which.split(",")
    ship = str((options or {}).get("ship", "0")).lower()
    if ship not in ("0", "1", "true", "false"):
        raise ValueError(f"ship must be 0 or 1, got {ship!r}")
    extra: dict[str, Any] = {"ship": True} if ship in ("1", "true") else {}
    if cfg is not None and cfg != CONFIG(budget):
        extra["config"] = cfg.to_params()
    return [SweepRun(f"{n}_s{s}_{budget}", {"agent": n, "seed": int(s), "budget": budget, **extra})
            for s in seeds for n in (chosen if which else agents_for_seed(budget, int(s)))]


def sweep_run_one(params: Mapping[str, Any]) -> dict:
    """One sweep run: get (or train) the agent and evaluate it (Table 1's methods on all three maps, the
    ablation/θ_obs agents on Map 2); the episode rows as JSON. The run's config is resolved here, once:
    ``params["config"]`` when the run carries one (:func:`sweep_runs`), else ``CONFIG(params["budget"])``."""
    name, budget = params["agent"], params["budget"]
    cfg = Ch06Config.from_params(params["config"]) if "config" in params else CONFIG(budget)
    seed = int(params["seed"])
    model, record = get_agent(name, seed, cfg, ship=bool(params.get("ship", False)),
                              command=f"navlab train ch06 --budget {budget} --seed {seed}"
                                      f"{' --ship' if params.get('ship') else ''}")
    maps = VALIDATION if name in TABLE1_AGENTS else ("map2",)
    ep = pd.concat([evaluate(model, name, level, cfg.eval_episodes, cfg) for level in maps], ignore_index=True)
    ep["seed"] = int(params["seed"])
    return {"episodes": ep.to_dict(orient="list"), "budget_trained": record.budget, "source": record.source}


def sweep_summarise(results: list[dict]) -> pd.DataFrame:
    frames = [pd.DataFrame(r["result"]["episodes"]) for r in results]
    return summarise(pd.concat(frames, ignore_index=True)) if frames else pd.DataFrame()


SWEEP = Sweep(runs=sweep_runs, run_one=sweep_run_one,
              options={"agents": "comma-separated subset of the agents (default: all of Tables 1-3)",
                       "ship": "1: a trained agent goes into the shipped set, data/pretrained/ch06/ (default 0: yours)"},
              summarise=sweep_summarise)


# ---------------------------------------------------------------------------------------------- run
def run(budget: str | None = None, seeds: Sequence[int] | None = None, progress: bool = True,
        sweep_dir: str | Path | None = None, n_jobs: int = 1, train_missing: bool | None = None,
        table23_seeds: Sequence[int] | None = None, cfg: Ch06Config | None = None) -> ExperimentResult:
    """Tables 1-3 (ours beside the paper's), training curves, claims.

    Table 1 uses every seed of ``seeds`` (rates pooled over seeds with Wilson intervals, plus the std over
    seeds); Tables 2-3 use ``table23_seeds`` (default: the seeds of ``seeds`` in :func:`ablation_seeds`,
    else the first seed), SaferSAC's Map-2 row included, so every row of a table has the same seeds.
    Agents come from the pretrained store (user-trained first, then shipped) or, with ``train_missing``, are
    trained on the spot; without it a missing agent's rows are left out and the claims that need it say so.
    ``train_missing=None`` (the default) trains unless training is off (:func:`navlab.pretrained.no_training`,
    ``NAVLAB_NO_TRAIN=1``, ``navlab report --no-train``): then the tables show the shipped agents there are, so a
    full set that is still being trained (33 agents, sessions apart) shows what is in rather than nothing.
    Tables 2-3 run through the sweep engine into ``sweep_dir`` (a temporary folder by default). The config is
    resolved here, once: ``CONFIG(budget)``, or ``cfg`` when given (a test's small config).
    """
    from navlab import papers
    from navlab.plotting import ch06 as plots

    cfg = resolve_config(budget, cfg)
    budget = cfg.budget
    if train_missing is None:
        train_missing = training_allowed()
    seeds = list(seeds) if seeds is not None else default_seeds(budget)
    if table23_seeds is None:
        table23_seeds = [s for s in seeds if s in ablation_seeds(budget)] or seeds[:1]
    t23 = [int(s) for s in table23_seeds]
    result = ExperimentResult(CHAPTER, budget, seeds)
    frames, records = [], {n: [] for n in _table_agents()}
    paths: dict = {}
    missing: list[str] = []
    wanted_pairs = [(n, s) for s in seeds for n in TABLE1_AGENTS] + \
                   [(n, s) for s in t23 for n in _table_agents() if n not in TABLE1_AGENTS]
    usable = {(n, s): train_missing or available_agent(n, s, cfg) is not None for n, s in wanted_pairs}
    for seed in seeds:
        for name in TABLE1_AGENTS:
            if not usable[(name, seed)]:
                missing.append(file_name(name, seed, budget))
                continue
            model, rec = get_agent(name, seed, cfg, progress=progress)
            records[name].append(rec)
            for level in VALIDATION:
                ep = evaluate(model, name, level, cfg.eval_episodes, cfg, keep_paths=2 if seed == seeds[0] else 0)
                trajectories = ep.attrs.pop("paths", [])  # arrays in attrs would break pandas.concat
                if seed == seeds[0]:
                    paths[(name, level)] = trajectories
                frames.append(ep.assign(seed=seed))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(sweep_dir) if sweep_dir is not None else Path(tmp)
        runs = []
        for r in sweep_runs(budget, t23, {"agents": ",".join(n for n in _table_agents() if n not in TABLE1_AGENTS)}, cfg):
            if usable[(r.params["agent"], r.params["seed"])]:
                runs.append(r)
            else:
                missing.append(file_name(r.params["agent"], r.params["seed"], budget))
        run_sweep(runs, sweep_run_one, out, n_jobs=n_jobs, progress=progress, desc="ch06 ablations + θ_obs")
        wanted = {r.run_id for r in runs}
        for res in load_results(out):
            if res["run_id"] in wanted:
                frames.append(pd.DataFrame(res["result"]["episodes"]))
    for name in _table_agents():
        if name not in TABLE1_AGENTS:
            for seed in t23:
                rec = available_agent(name, seed, cfg)
                if rec is not None:
                    records[name].append(rec)
    episodes = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(
        columns=["agent", "map", "episode", "return", "outcome", "success", "collision", "time", "shortest", "path",
                 "min_clearance", "seed"])
    abl = episodes[episodes["seed"].isin(t23) & (episodes["map"] == "map2")]
    empty = pd.DataFrame(columns=["agent", "method", "map", "episodes", "ACR", "SR", "SR_low", "SR_high", "CR", "NT",
                                  "SPL"])
    t1_eps = episodes[episodes["agent"].isin(TABLE1_AGENTS)]
    t1 = summarise(t1_eps) if len(t1_eps) else empty.copy()
    t1 = t1.merge(seed_spread(t1_eps), on=["agent", "map"], how="left") if len(t1) else t1
    result.tables["table1_vs_paper"] = with_paper(t1.drop(columns="agent"), papers.table(STUDY, "table1"), ["map", "method"])
    s23 = summarise(abl) if len(abl) else empty.copy()
    t2 = s23[s23["agent"].isin(TABLE2_AGENTS)].copy()
    result.tables["table2_vs_paper"] = with_paper(t2.drop(columns=["agent", "map"]), papers.table(STUDY, "table2"),
                                                  ["method"])
    t3 = s23[s23["agent"].isin(TABLE3_AGENTS)].copy()
    t3["theta_obs"] = [AGENTS[a].theta_obs for a in t3["agent"]]
    result.tables["table3_vs_paper"] = with_paper(t3.drop(columns=["agent", "map", "method"]),
                                                  papers.table(STUDY, "table3").astype({"theta_obs": float}), ["theta_obs"])
    summary = summarise(episodes) if len(episodes) else empty.copy()
    result.tables["episodes"] = episodes
    result.tables["training"] = pd.DataFrame([{"agent": n, "seed": r.seed, "budget": r.budget, "source": r.source,
                                               "train_seconds": r.extra.get("train_seconds"),
                                               "steps_per_second": r.extra.get("steps_per_second"),
                                               "actor_loss_roughness": record_roughness(r.extra)}
                                              for n, rs in records.items() for r in rs],
                                             columns=["agent", "seed", "budget", "source", "train_seconds",
                                                      "steps_per_second", "actor_loss_roughness"])
    result.figures["training_curves"] = plots.training_curves({n: records[n] for n in TABLE1_AGENTS})
    result.figures["actor_loss"] = plots.actor_loss({n: records[n] for n in TABLE1_AGENTS})
    result.figures["sr_tables"] = plots.sr_bars(t1, [AGENTS[n].label for n in TABLE1_AGENTS],
                                                papers.table(STUDY, "table1"))
    result.extra.update(records=records, paths=paths, summary=summary, missing=missing, table1_seeds=seeds,
                        table23_seeds=t23)
    result.claims = claims(episodes, records, missing, ablation_episodes=abl)
    return result


EXPERIMENT = Experiment(
    name=CHAPTER,
    title="SaferSAC vs SAC and TD3 in the 2.5D world: Tables 1-3 (maps, ablations, θ_obs)",
    study=STUDY,
    run=run,
    default_seeds=default_seeds,
    train=train,
    sweep=SWEEP,
    key_figures=("training_curves", "sr_tables"),
    agent_quality=agent_quality,
)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m navlab.experiments.ch06 compact-records [--source shipped|user]``."""
    import argparse

    ap = argparse.ArgumentParser(prog="python -m navlab.experiments.ch06")
    sub = ap.add_subparsers(dest="command", required=True)
    cp = sub.add_parser("compact-records", help="bound the training histories stored in ch06 agent records")
    cp.add_argument("--source", choices=("shipped", "user"), default="shipped")
    cp.add_argument("--max-points", type=int, default=HISTORY_POINTS)
    args = ap.parse_args(argv)
    paths = compact_records(args.source, args.max_points)
    for path in paths:
        print(f"rewrote {path}")
    print(f"{len(paths)} record(s) compacted ({args.source})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
