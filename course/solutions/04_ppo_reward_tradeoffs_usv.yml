# Worked solutions of notebooks/04_ppo_reward_tradeoffs_usv.ipynb (instructors only); see 01_*.yml.
- exercise: "Exercise 1 — reward arithmetic"
  marker: "gamma_oa_answer = None"
  mode: line
  notes: |
    At χ_T = 0, R_TC = γ_TC (Eq. 10). One buoy at d costs γ_OA·exp(−(d/β)⁴) (Eq. 11). Equal when
    γ_OA = γ_TC / exp(−(20/25)⁴) = 0.05 / exp(−0.4096) = 0.0753.
  solution: |
    gamma_oa_answer = 0.05 / np.exp(-((20 / 25) ** 4))  # 0.0753
- exercise: "Exercise 2 — choosing weights"
  marker: "MY_CA1_CHOICE = None"
  mode: line
  tags: [raises-exception]  # at smoke (3 episodes) the check rightly refuses every choice
  notes: |
    Pool each Table 1 agent's episodes over seeds and take the one whose Wilson 95 % interval has the highest
    lower end. At smoke no agent passes honestly (3 episodes); run at quick. What the passing agents share:
    a γ_OA that is not large against γ_TC *and* a γ_TC large enough to pull to the target — in our table the
    ratio alone does not order them (compare C_2_2 and C_2_3).
  solution: |
    from navlab.claims import wilson_interval
    ca1 = summaries["CA1"]
    ca1 = ca1[ca1["name"].str.count("_") == 2]  # the Table 1 grid, not the D1/D2 rows
    k = (ca1["target_reached"] / 100 * ca1["episodes"]).groupby(ca1["name"]).sum().round().astype(int)
    n = ca1.groupby("name")["episodes"].sum()
    lower = {name: wilson_interval(int(k[name]), int(n[name]))[0] for name in n.index}
    MY_CA1_CHOICE = max(lower, key=lower.get)
- exercise: "Exercise 3 — predict, then test"
  marker: "MY_PREDICTION = None"
  mode: line
  tags: [raises-exception]  # with the session-3 quick agents the speed falls outside the band (see notes)
  notes: |
    γ_OA = 0.3 lies between the grid's γ_OA = 0.1 and 1 (at γ_TC = 0.05: C_1_2 and C_2_2); interpolate their
    measured points on a log scale of γ_OA. Expect more clearance and a lower speed than C_1_2. The band is
    one std over the successful episodes, so a reasoned interpolation often passes and a guess does not.
    With the quick agents shipped in session 3 (SB3 defaults, force/moment action) it does not: the shipped
    γ_OA = 0.3 agent keeps about 32 ± 11 m at 1.40 ± 0.31 m/s (67 % success, 200 variations), so the
    interpolated clearance (~32 m) is inside the band but the interpolated speed (~1.0 m/s) is not — C_2_2
    at quick reaches the target in a handful of episodes, slowly, and pulls the interpolation down. Discuss
    it: the trade-off is not linear in γ_OA, and a grid point that rarely succeeds is a poor anchor.
  solution: |
    pts = summaries["CA1"].groupby("name")[["min_distance", "mean_velocity"]].mean().loc[["C_1_2", "C_2_2"]]
    w = np.log(0.3 / 0.1) / np.log(1.0 / 0.1)
    MY_PREDICTION = tuple(((1 - w) * pts.iloc[0] + w * pts.iloc[1]).fillna(pts.mean()))
- exercise: "Exercise 4 — GAE"
  marker: "def gae(rewards, values, episode_starts, last_values, last_dones, gamma, lam):"
  mode: cell
  notes: |
    Backwards: done_t is episode_starts[t + 1] (last_dones at the last step); both the bootstrap γV(s_{t+1})
    and the carried γλA_{t+1} stop at an episode end.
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
- exercise: "Exercise 5 — the clipped surrogate"
  marker: "def clipped_surrogate(advantages, log_prob_new, log_prob_old, clip_range):"
  mode: function
  notes: |
    ρ = exp(log π_new − log π_old); the pessimistic min of the clipped and unclipped terms, averaged, negated.
  solution: |
    def clipped_surrogate(advantages, log_prob_new, log_prob_old, clip_range):
        """PPO's policy loss (a float)."""
        ratio = np.exp(log_prob_new - log_prob_old)
        clipped = np.clip(ratio, 1 - clip_range, 1 + clip_range)
        return float(-np.minimum(ratio * advantages, clipped * advantages).mean())
