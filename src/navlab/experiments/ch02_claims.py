"""Chapter 02's claims: the paper's findings (§5.2, Figs. 33-34, 39-40, Table 1) judged with :mod:`navlab.claims`.

Each rule is stated in the verdict it gives: distance and collision-free flights against each reference, max Q
rising (by construction with these rewards, a fact and not a reproduced claim), the skill a rising Q is read as
(:func:`q_ranks_the_reward`: Q orders the actions as the cell reward does, against a shuffled-reward control), the loss diverging past 150 000 steps beyond Q's own growth
(:func:`loss_diverges`), the scripted scenes, and the filtered HC-SR04's error and reading time.
"""

from __future__ import annotations

import pandas as pd

from navlab import claims as C
from navlab.envs.aero.ultrasonic import HCSR04
from navlab.experiments.ch02_config import PAPER_DISTANCES_CM, STUDY, Ch02Config, as_config, env_params_for
from navlab.experiments.ch02_flights import reading_time_bound
from navlab.papers import table as paper_table

__all__ = ["loss_diverges", "q_ranks_the_reward", "make_claims"]


def _per_seed(ev: pd.DataFrame, policy: str, col: str = "distance_m") -> list[float]:
    return ev[ev["policy"] == policy].groupby("seed")[col].mean().tolist()


def _window_means(hist: pd.DataFrame, col: str, lo: float, hi: float) -> list[float]:
    w = hist[(hist["timestep"] > lo) & (hist["timestep"] <= hi)]
    return w.groupby("seed")[col].mean().tolist()


def _max_q_reason(cfg: Ch02Config) -> str:
    p = env_params_for(cfg)
    g = cfg.gamma
    return (f"every step's reward is the free share of the chosen cell, in [0, 1] ({p.collision_penalty:g} only on the "
            f"collision that ends an episode), so Q bootstraps from about 0 towards positive values up to "
            f"r/(1 − γ) = 1/(1 − {g:g}) = {1 / (1 - g):g}: the maximum Q-value rises for any learner, good or bad, "
            "and says nothing about avoiding trees")



def _scaled_loss(hist: pd.DataFrame, lo: float, hi: float) -> list[float]:
    """Per seed: the window's mean loss over the square of its mean max Q (NaN where max Q is 0)."""
    w = hist[(hist["timestep"] > lo) & (hist["timestep"] <= hi)]
    g = w.groupby("seed")
    q2 = g["max_q"].mean() ** 2
    return (g["loss"].mean() / q2.where(q2 > 0)).tolist()


def loss_diverges(hist: pd.DataFrame, before: tuple[float, float] = (100_000, 150_000),
                  after: tuple[float, float] = (150_000, 200_000)) -> C.Decision:
    """Does the TD loss diverge between the ``before`` and ``after`` windows (Fig. 33), beyond Q's own growth?

    The TD error scales with Q: if every Q-value grows by a factor c, the square error grows by c² and SB3's
    Huber loss by between c and c². A loss that grows only because Q's scale grows is not a divergence, so the
    rule asks for two things at once (:func:`navlab.claims.agree`): the raw loss rises beyond the spread over
    seeds, **and** the loss over (mean max Q)² (the largest a pure Q-scale growth can make the loss grow) rises
    beyond the spread over seeds. ``yes`` (``no``) only when both rise (both fall). For the Huber loss in its
    linear range the scaled loss falls under a pure scale growth, so the rule is conservative: it can miss a
    divergence in which Q explodes with the loss, but it never calls a scale growth a divergence.
    """
    raw = C.greater(_window_means(hist, "loss", *after), _window_means(hist, "loss", *before),
                    names=("loss after", "loss before"), fmt="{:.4g}")
    scaled = C.greater(_scaled_loss(hist, *after), _scaled_loss(hist, *before),
                       names=("loss/(max Q)² after", "loss/(max Q)² before"), fmt="{:.3g}")
    return C.agree({"raw loss rises": raw, "loss / (max Q)² rises": scaled},
                   rule=f"the mean loss over {after[0]:g}–{after[1]:g} steps above {before[0]:g}–{before[1]:g} "
                        "beyond the spread over seeds, AND the same for the loss over (mean max Q)², so that a loss "
                        "growing only with the Q scale is not a divergence")


def q_ranks_the_reward(ranking: pd.DataFrame) -> C.Decision:
    """Does the learned Q order the 25 actions as the depth-cell reward does, beyond chance?

    ``ranking``: one row per state (``seed, rho, rho_shuffled``, :func:`~navlab.experiments.ch02_flights.
    q_reward_ranking`). Per seed, the mean Spearman ρ between Q(s, ·) and the cells' rewards must exceed the mean
    ρ against the same rewards shuffled across the cells, beyond the spread over seeds (``greater``: mean ± std
    ranges apart, at least 2 seeds). Unlike "max Q rises", a learner without the skill fails it: an untrained or
    image-blind Q scores as its control (tests/test_ch02_experiment.py shows both).
    """
    if ranking is None or ranking.empty:
        return C.undetermined("rule: per seed, mean Spearman ρ(Q(s,·), cell reward) above ρ against the shuffled "
                              "rewards, beyond the spread over seeds; no states measured")
    g = ranking.groupby("seed")
    return C.greater(g["rho"].mean().tolist(), g["rho_shuffled"].mean().tolist(),
                     names=("ρ(Q, cell reward)", "ρ(Q, shuffled reward)"), fmt="{:.3f}")


def make_claims(cfg: Ch02Config | str, ev: pd.DataFrame, hist: pd.DataFrame, scenes: pd.DataFrame,
                us: pd.DataFrame, ranking: pd.DataFrame | None = None) -> pd.DataFrame:
    """The chapter's claims table from the evaluation (``ev``: one row per flight, policy, seed), the training
    ``hist`` (seed, timestep, loss, max_q), the scripted ``scenes``, the raw ultrasonic table ``us`` and the
    Q-ranking states (``ranking``: seed, rho, rho_shuffled; None: not measured).

    ``cfg``: the run's config, or a budget name (tests of the claim rules call it so)."""
    cfg = as_config(cfg)
    budget = cfg.budget
    rows = []
    dqn = ev[ev["policy"] == "dqn"]
    for ref in ("random", "straight", "reactive"):
        r = ev[ev["policy"] == ref]
        dist = C.greater(_per_seed(ev, "dqn"), _per_seed(ev, ref), names=("DQN", ref), fmt="{:.1f}")
        rate = C.rate_greater(int(dqn["collision_free"].sum()), len(dqn), int(r["collision_free"].sum()), len(r),
                              names=("DQN", ref))
        d = C.combine([dist, rate], what="measures (distance, collision-free 300-step flights)")
        rows.append(C.claim(
            f"the trained DQN avoids trees better than {ref} flight",
            "the drone avoids the trees after training (§5.2, Figs. 39–40); no numbers",
            f"distance before a collision: DQN {C.fmt_spread(_per_seed(ev, 'dqn'), '{:.1f}')} m vs "
            f"{ref} {C.fmt_spread(_per_seed(ev, ref), '{:.1f}')} m; collision-free: DQN "
            f"{C.fmt_rate(int(dqn['collision_free'].sum()), len(dqn))}, {ref} "
            f"{C.fmt_rate(int(r['collision_free'].sum()), len(r))}",
            d))
    # max Q rises (Fig. 34)
    if hist.empty:
        dq = C.undetermined("rule: max Q over the last fifth of training above the first fifth beyond the "
                            "spread over seeds; no training history recorded")
        ours = "no history"
    else:
        t_max = hist["timestep"].max()
        t_min = hist["timestep"].min()
        span = t_max - t_min
        early = _window_means(hist, "max_q", t_min - 1, t_min + 0.2 * span)
        late = _window_means(hist, "max_q", t_max - 0.2 * span, t_max)
        measured = C.greater(late, early, names=("max Q, last fifth", "max Q, first fifth"))
        ours = f"max Q first fifth {C.fmt_spread(early)}, last fifth {C.fmt_spread(late)}"
        dq = C.by_construction(_max_q_reason(cfg),
                               measured=f"{measured.holds} ({measured.evidence.split('; ', 1)[-1]})")
    rows.append(C.claim("the maximum Q-value rises during training (holds by construction with these rewards, not a "
                        "sign of learning)", "Fig. 34: max Q rises over the iterations", ours, dq))
    # the skill a rising Q is read as: Q knows which cells are free (replaces "max Q rises" as the test of learning)
    if ranking is None or ranking.empty:
        ours = "not measured"
    else:
        g = ranking.groupby("seed")
        ours = (f"mean Spearman ρ over {len(ranking)} states of greedy flights: Q vs cell reward "
                f"{C.fmt_spread(g['rho'].mean().tolist(), '{:.3f}')}, vs shuffled reward "
                f"{C.fmt_spread(g['rho_shuffled'].mean().tolist(), '{:.3f}')}")
    rows.append(C.claim("the learned Q ranks the 25 actions as the depth-cell reward does (beyond a shuffled-reward "
                        "control; a learner without the skill fails this)",
                        "Fig. 34: max Q rises (read as learning); not measured in the paper", ours,
                        q_ranks_the_reward(ranking)))
    # the loss diverges past 150 000 iterations (Fig. 33)
    if hist.empty or hist["timestep"].max() < 190_000:
        dl = C.undetermined("rule: mean loss over 150k–200k steps above 100k–150k beyond the spread over "
                            "seeds; needs training past 150 000 steps (the full budget trains 200 000), this "
                            f"run ({budget}) trained {0 if hist.empty else int(hist['timestep'].max())}")
        ours = "not trained that far"
    else:
        dl = loss_diverges(hist)
        before = _window_means(hist, "loss", 100_000, 150_000)
        after = _window_means(hist, "loss", 150_000, 200_000)
        nb, na = _scaled_loss(hist, 100_000, 150_000), _scaled_loss(hist, 150_000, 200_000)
        ours = (f"loss 100k–150k {C.fmt_spread(before, '{:.4f}')}, 150k–200k {C.fmt_spread(after, '{:.4f}')}; "
                f"loss / (max Q)² {C.fmt_spread(nb, '{:.3g}')} → {C.fmt_spread(na, '{:.3g}')}")
    rows.append(C.claim("the loss diverges past 150 000 iterations", "§5.2, Fig. 33", ours, dl))
    # scripted scenes
    for scene, text in (("one_tree", "dodges one tree straight ahead (Fig. 39)"),
                        ("two_trees", "passes between two trees (Fig. 40)")):
        s = scenes[(scenes["scene"] == scene) & (scenes["policy"] == "dqn")]
        k, n = int(s["success"].sum()), len(s)
        st = scenes[(scenes["scene"] == scene) & (scenes["policy"] == "straight")]
        ks, ns = int(st["success"].sum()), len(st)
        kc = int((~s["collided"].astype(bool)).sum())
        rows.append(C.claim(
            f"the DQN {text}", "one flight shown: the drone passes the obstacle and flies on",
            f"past the trees without a collision: DQN {C.fmt_rate(k, n)} of scripted flights (offsets × seeds), "
            f"straight {C.fmt_rate(ks, ns)}; DQN flights without a collision (passed or not): {C.fmt_rate(kc, n)}",
            C.rate_at_least(k, n, 0.5, name="DQN scene success")))
    # Table 1
    paper = paper_table(STUDY, "table1")
    for ref in ("output", "median"):
        u = us[us["reference"] == ref]
        per = {f"{d} cm": C.below(u[u["dist_real_cm"] == d]["error_pct"].tolist(), 1.5, name=f"error % at {d} cm")
               for d in PAPER_DISTANCES_CM}
        de = C.every(per, what="distances")
        worst = u.groupby("dist_real_cm")["error_pct"].mean()
        rows.append(C.claim(
            f"the filtered HC-SR04 error stays below 1.5 % (previous value = previous {ref})",
            f"Table 1: errors {paper['error_pct'].min():.2f}–{paper['error_pct'].max():.2f} % at 35–450 cm "
            "(450 cm is beyond the 400 cm spec)",
            f"mean error per distance {worst.min():.2f}–{worst.max():.2f} % (worst at {int(worst.idxmax())} cm); "
            f"within the 400 cm spec at most {worst[worst.index <= 400].max():.2f} %",
            de))
    ut = us[us["reference"] == "output"]
    bound = reading_time_bound()
    measured_max = float(ut["cost_time_s"].max())
    rows.append(C.claim(
        "a filtered reading costs less than 0.2 s (true by construction of the simulated sensor)",
        f"Table 1: {paper['cost_time_s'].min():.4f}–{paper['cost_time_s'].max():.4f} s",
        f"simulated acquisition {ut['cost_time_s'].min():.4f}–{measured_max:.4f} s per reading "
        f"(5 pings); our filter's compute {ut['cpu_time_s'].mean() * 1e6:.0f} µs",
        C.by_construction(f"a simulated reading lasts 5 pings × (echo time + trigger + {HCSR04().settle_s * 1e3:g} ms "
                          f"settle), at most {bound:.4f} s at Table 1's farthest {max(PAPER_DISTANCES_CM)} cm, below "
                          "0.2 s whatever the filter does", check=bound < 0.2 and measured_max <= bound + 1e-9,
                          measured=f"{measured_max:.4f} s at most")))
    return C.claims_table(rows)
