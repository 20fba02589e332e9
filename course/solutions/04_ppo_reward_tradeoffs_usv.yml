# Worked solutions of notebooks/04_ppo_reward_tradeoffs_usv.ipynb (instructors only); see 01_*.yml.
# Exercises in the order the notebook shows them (renumbered: the old 4, 5, 1, 2, 3 are now 1-5).
- exercise: "Exercise 1 — GAE"
  marker: "def gae(rewards, values, episode_starts, last_values, last_dones, gamma, lam):"
  mode: cell
  notes: |
    Backwards: done_t is episode_starts[t + 1] (last_dones at the last step); both the bootstrap γV_φ(s_{t+1})
    and the carried γλÂ_{t+1} stop at an episode end.
  solution: |
    def gae(rewards, values, episode_starts, last_values, last_dones, gamma, lam):
        """(T, n_envs) GAE advantages, computed backwards."""
        T = len(rewards)
        adv = np.zeros_like(rewards, dtype=float)
        carried = np.zeros_like(last_values, dtype=float)
        for t in reversed(range(T)):
            not_done = 1.0 - (last_dones if t == T - 1 else episode_starts[t + 1])
            next_value = last_values if t == T - 1 else values[t + 1]
            delta = rewards[t] + gamma * next_value * not_done - values[t]
            carried = delta + gamma * lam * not_done * carried
            adv[t] = carried
        return adv


    print(exercises.check_gae(gae))
- exercise: "Exercise 2 — the clipped surrogate"
  marker: "def clipped_surrogate(advantages, log_prob_new, log_prob_old, clip_range):"
  mode: function
  notes: |
    ρ_t = exp(log π_θ − log π_θold); the pessimistic min of the clipped and unclipped terms, averaged, negated.
  solution: |
    def clipped_surrogate(advantages, log_prob_new, log_prob_old, clip_range):
        """PPO's policy loss (a float)."""
        ratio = np.exp(log_prob_new - log_prob_old)
        clipped = np.clip(ratio, 1 - clip_range, 1 + clip_range)
        return float(-np.minimum(ratio * advantages, clipped * advantages).mean())
- exercise: "Exercise 3 — reward arithmetic"
  marker: "gamma_oa_answer = None"
  mode: line
  notes: |
    At χ_T = 0, R_TC = w_TC (Eq. 10; the paper's γ_{CA,TC}). One buoy at d costs w_OA·exp(−(d/β)⁴) (Eq. 11).
    Equal when w_OA = w_TC / exp(−(20/25)⁴) = 0.05 / exp(−0.4096) = 0.0753.
  solution: |
    gamma_oa_answer = 0.05 / np.exp(-((20 / 25) ** 4))  # 0.0753
- exercise: "Exercise 4 — choosing weights"
  marker: "MY_CA1_CHOICE = None"
  mode: line
  notes: |
    Pool each Table 1 agent's episodes over seeds, compute its Wilson 95 % interval and take the agent whose
    interval has the highest lower end (the check recomputes all of them; ties pass). With the shipped quick
    agents that is C_1_3, 84.5 % [81.4, 87.2] over 600 episodes, just ahead of C_1_1 (lower end 80.0 %) and
    C_1_2 (79.4 %): the three intervals overlap, so the choice is the safest bet, not a significantly better
    agent. At smoke (9 episodes per agent) it is C_1_2, 9/9, [70.1, 100]: the same rule, on far too few
    episodes to mean much. What the best agents share: a w_OA that is not large against w_TC *and* a w_TC
    large enough to pull to the target — in our table the ratio alone does not order them (compare C_2_2,
    ratio 20, with C_2_3, ratio 10: both far below the w_OA = 0.1 row). Why not "an interval wholly above
    90 %", as the exercise once asked: no quick agent has one, so the worked solution failed at the
    classroom budget.
  solution: |
    from navlab.claims import wilson_interval
    ca1 = summaries["CA1"]
    ca1 = ca1[ca1["name"].str.fullmatch(r"C_\d_\d")]  # the Table 1 grid, not the D1/D2 rows
    k = (ca1["target_reached"] / 100 * ca1["episodes"]).groupby(ca1["name"]).sum().round().astype(int)
    n = ca1.groupby("name")["episodes"].sum()
    lower = {name: wilson_interval(int(k[name]), int(n[name]))[0] for name in n.index}  # the rate we can vouch for
    MY_CA1_CHOICE = max(lower, key=lower.get)
- exercise: "Exercise 5 — predict, then test"
  marker: "MY_PREDICTION = None"
  mode: line
  notes: |
    Reason from the reward. Clearance: one buoy's penalty w_OA·exp(−(d/β)⁴) outweighs the best target-course
    reward w_TC inside d* = β·(ln(w_OA/w_TC))^(1/4) — Exercise 3's balance solved for the distance. At w_OA =
    0.3, w_TC = 0.05 that is 25·(ln 6)^(1/4) = 28.9 m: the agent is pushed away from a buoy until about there.
    (The same rule gives 32.9 m for C_2_2 and 30.8 m for C_2_3, which measure 35.2 and 30.7 m at quick; it
    misses the w_OA = 0.1 row, whose closest approach is set by the route, not by the penalty — check it on
    the table.) Speed: outside d* this agent is paid as C_1_2 is (same w_TC, a penalty that reaches less far),
    so take C_1_2's mean speed. The grid's w_OA = 1 agent is a poor anchor: C_2_2 reaches the target in only
    a third of its episodes at quick, and its successful episodes are the slow ones (0.67 m/s). What the
    shipped quick agent does: 32.0 ± 10.9 m at 1.40 ± 0.31 m/s (134 of 200 episodes reach the target); the
    prediction (28.9 m, 1.41 m/s) is inside both bands. The interpolation on a log scale of w_OA between C_1_2
    and C_2_2, which the first version of this solution used, gives (26.3 m, 1.06 m/s) at quick: its speed falls
    outside the band — the trade-off is not linear in w_OA, and a grid point that rarely succeeds pulls it
    down. Discuss both with the class. The grading uses at least 200 evaluation episodes (the cached
    evaluation of the shipped agent) also at smoke, so the same prediction is graded against the same band.
  solution: |
    w_oa, w_tc, beta = 0.3, 0.05, 25.0
    d_star = beta * np.log(w_oa / w_tc) ** 0.25  # where one buoy's penalty falls to the best course reward: 28.9 m
    speed = summaries["CA1"].groupby("name")["mean_velocity"].mean()["C_1_2"]  # same w_TC, a shorter-reaching penalty
    MY_PREDICTION = (float(d_star), float(speed))
