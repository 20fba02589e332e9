# Worked solutions of notebooks/01_q_learning_vs_sarsa.ipynb (instructors only).
# `python -m navlab.course solutions` writes course/_build/solutions/01_q_learning_vs_sarsa.ipynb: the
# student notebook with each template cell (found by `marker`) replaced by `solution` (mode "cell") or the
# marked line replaced (mode "line"), a "Worked solution" note before it. The leak check refuses a
# notebooks/ copy that holds a solution line.
- exercise: "Exercise 0 — one Bellman sweep"
  marker: "def q_pi_sweep(q, model, policy, gamma):"
  mode: cell
  notes: |
    `q[model.next_state]` is `q(s', ·)` for every `(s, a)`, shape `(n_states, 4, 4)`. The expectation
    equation weights it with `policy[model.next_state]` (π at the **next** state) and sums over the last
    axis; the optimality equation takes the max. `np.where(model.terminal, 0, ...)` drops the future after
    the goal or an obstacle. Common mistakes the check names: bootstrapping after a terminal move, π(·|s)
    instead of π(·|s'), a max in q_π.
  solution: |
    import numpy as np


    def q_pi_sweep(q, model, policy, gamma):
        """r(s,a) + γ Σ_a' π(a'|s') q(s',a'), and just r(s,a) after a terminal move."""
        follow = (policy[model.next_state] * q[model.next_state]).sum(axis=-1)
        return model.reward + gamma * np.where(model.terminal, 0.0, follow)


    def q_star_sweep(q, model, gamma):
        """r(s,a) + γ max_a' q(s',a'), and just r(s,a) after a terminal move."""
        follow = q[model.next_state].max(axis=-1)
        return model.reward + gamma * np.where(model.terminal, 0.0, follow)
- exercise: "Exercise 1 — Expected SARSA"
  marker: "def expected_sarsa_target(reward, q_next_row, gamma, epsilon, terminated):"
  mode: cell
  notes: |
    π gives ε/4 to every action and shares 1 − ε among the greedy ones (ties!); the expectation is the
    dot product with Q(s', ·). After a terminal step the target is r.
  solution: |
    import numpy as np

    def expected_sarsa_target(reward, q_next_row, gamma, epsilon, terminated):
        """Return the Expected SARSA target (a float)."""
        if terminated:
            return float(reward)
        q_next_row = np.asarray(q_next_row, dtype=float)
        best = q_next_row == q_next_row.max()
        pi = np.full(len(q_next_row), epsilon / len(q_next_row))
        pi[best] += (1.0 - epsilon) / best.sum()
        return float(reward + gamma * pi @ q_next_row)
- exercise: "Exercise 2 — SARSA as ε → 0"
  marker: "PREDICTION = None"
  mode: line
  notes: |
    SARSA's target (Eq. 8) values the ε-greedy policy it follows; with less exploration the chance of a
    random step into the cliff falls, the edge row's values rise towards q_*, and the greedy path moves to
    the edge: at ε = 0.01 it is shorter than at ε = 0.2 (the ε panel of section 1 shows the same exactly).
    With few episodes (smoke) the measurement can be noisy; at quick it shows the trend.
  solution: |
    PREDICTION = "shorter"  # less exploration: the edge is safer for the policy SARSA evaluates
- exercise: "Exercise 3 — a map of your own"
  marker: "MY_MAP = None"
  mode: line
  notes: |
    A one-cell corridor between two rows of obstacles (−200, terminal) is the short route; a detour over
    open cells exists. Each corridor step carries an ε/4 chance, on either side, of a random step into an
    obstacle; SARSA's target counts it and takes the detour (16 vs 10 steps in every seed), Q-learning's
    does not. The cliff world itself fails the check here: SARSA keeps only about one row away (+2 steps).
  solution: |
    MY_MAP = "...........\n...........\n.#########.\nS.........G\n.#########."
