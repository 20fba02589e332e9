# Worked solutions of notebooks/03_dqn_vs_a2c_connectivity.ipynb (instructors only); see 01_*.yml.
# Exercises in the order the notebook shows them (renumbered: the old 1, 4, 5, 2, 3 are now 1-5).
- exercise: "Exercise 1 — the broken-line overhead"
  marker: "BROKEN_LINE = None"
  mode: line
  notes: |
    Start [0, 0] to the goal centre [250, 500]: dx = 250, dy = 500. The diagonal run covers min(dx, dy) = 250 m
    in both x and y, so it is 250·√2 = 353.6 m long; the straight run covers the rest of dy, 250 m. The broken
    line is 603.6 m, the straight line √(250² + 500²) = 559.0 m: 44.5 m (8.0 %) longer.
  solution: |
    BROKEN_LINE = (250 * 2 ** 0.5, 250.0, 250 * 2 ** 0.5 + 250.0 - (250 ** 2 + 500 ** 2) ** 0.5)  # (353.6, 250.0, 44.5)
- exercise: "Exercise 2 — DQN's TD loss"
  marker: "def dqn_td_loss(batch):"
  mode: cell
  notes: |
    Q(s, a) of the **online** net for the action taken; the target from the **target** net, no bootstrap
    where done = 1; SB3's Huber loss (smooth L1 with β = 1), averaged over the batch.
  solution: |
    def dqn_td_loss(batch):
        """Mean Huber loss between Q(s, a) of the online net and the target net's TD target."""
        q_sa = batch.q_online[np.arange(len(batch.actions)), batch.actions]
        target = batch.rewards + batch.gamma * (1.0 - batch.dones) * batch.q_next_target.max(axis=1)
        x = q_sa - target
        return float(np.where(np.abs(x) < 1.0, 0.5 * x ** 2, np.abs(x) - 0.5).mean())
- exercise: "Exercise 3 — A2C's advantages and losses"
  marker: "def a2c_advantages(rewards, values, episode_starts, last_values, last_dones, gamma):"
  mode: cell
  notes: |
    Backwards from the critic's value after the rollout (zero if the last step ended its episode); the
    carried return is cut where episode_starts[t + 1] = 1. Advantage Â_t = G_t − V(s_t). Losses: −mean(Â·log π),
    mean((G − V)²), −mean(entropy).
  solution: |
    def a2c_advantages(rewards, values, episode_starts, last_values, last_dones, gamma):
        """(T, n_envs) advantages G_t − V(s_t) with bootstrapped n-step returns."""
        T = len(rewards)
        returns = np.zeros_like(rewards, dtype=float)
        nxt = last_values * (1.0 - last_dones)
        for t in reversed(range(T)):
            if t < T - 1:
                nxt = nxt * (1.0 - episode_starts[t + 1])
            returns[t] = rewards[t] + gamma * nxt
            nxt = returns[t]
        return returns - values


    def a2c_losses(advantages, returns, values, log_prob, entropy):
        """(policy_loss, value_loss, entropy_loss) as SB3's A2C computes them."""
        return -(advantages * log_prob).mean(), ((returns - values) ** 2).mean(), -entropy.mean()

- exercise: "Exercise 4 — the price of a wall"
  marker: "NLOS_DROP_DB = None"
  mode: line
  notes: |
    Only the path-loss exponent changes (β = 2.1 → 4), so the drop is 10·(β_N − β_L)·log10(d) with d the 3-D
    distance: (x² + Δh²)^(1/2) (Δh: the thesis's Δγ) = √(150² + 80²) = 170 m. 10 · 1.9 · log10(170) = 42.4 dB.
  solution: |
    NLOS_DROP_DB = 10 * (4.0 - 2.1) * math.log10(math.hypot(150.0, 80.0))  # 42.4 dB
- exercise: "Exercise 5 — make DQN and A2C disagree"
  marker: "PLACEMENT = None"
  mode: line
  notes: |
    A coarse search over one BS's position on the last part of the start-0 route (BS 2 at x = 210–270 m,
    y = 330–450 m); invalid placements (inside a building) raise ValueError and are skipped. On the shipped
    agents this search finds gaps well above the 1 dB margin (the default city: 0.69 dB; BS 2 at (270, 390):
    3.8 dB; tests/test_exercises_ch03.py checks such placements). Look at the two paths at the best placement:
    typically the BS sits near one agent's path and farther from the other's, so only one of them flies
    through its ring of nulls or its strong signal.
  solution: |
    scores = {}
    for x in (210, 270):  # BS 2 moved onto the start-0 route; each call flies both agents, so stay coarse
        for y in (330, 390, 450):
            try:
                scores[(2, x, y)] = disagreement(2, x, y)
            except ValueError:  # a BS inside a building
                pass
    PLACEMENT = max(scores, key=scores.get)
    print("best placement of the coarse search:", PLACEMENT, f"{scores[PLACEMENT]:.2f} dB apart")
