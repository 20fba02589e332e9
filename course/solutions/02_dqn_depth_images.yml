# Worked solutions of notebooks/02_dqn_depth_images.ipynb (instructors only); see 01_*.yml.
- exercise: "Exercise A — the corrected Eq. 11"
  marker: "def my_theta(i, fov_h_deg, n):"
  mode: function
  notes: |
    The image is split into N equal columns, each FOV_h/N degrees wide; action i heads for the centre of
    column i. Column centres sit at (i + ½)·FOV_h/N from the left edge, i.e. (i − (N − 1)/2)·FOV_h/N from the
    optical axis: for FOV_h = 90°, N = 5 that is −36, −18, 0, 18, 36°. The printed Eq. 11 divides by N² and
    offsets by N² − 1, so every angle is ≤ 0 (section 2 prints the printed angles before the exercise and the
    corrected ones after its check). Mistakes the check rejects: FOV_h/N²
    (the printed form), (i − N/2) (not symmetric: −45 … 27), and radians instead of degrees.
  solution: |
    def my_theta(i, fov_h_deg, n):
        """ψ_i (the paper's θ_i) in degrees: the centre of image column i of n, measured from the optical axis (+ = right)."""
        cell = fov_h_deg / n            # each of the n columns spans FOV_h / N degrees
        offset = i - (n - 1) / 2        # column index counted from the middle column: −2 … 2 for N = 5
        return cell * offset            # corrected Eq. 11: (FOV_h / N)·(i − (N − 1)/2)
- exercise: "Exercise B — SB3's DQN loss on a replay batch"
  marker: "def my_dqn_loss(q, q_next_target, actions, rewards, dones, gamma):"
  mode: function
  notes: |
    Three steps, each one line. (1) Q_φ(s_b, a_b): pick, in each row of the **online** net's output, the
    column of the action taken (fancy indexing with `np.arange(B)`). (2) The TD target from the **target**
    net: y = r + γ (1 − d) max_a' Q_φ̄(s', a') (the paper's θ⁻); a collision (d = 1) ends the flight, so nothing is
    bootstrapped after it — the batch holds at least two such transitions. (3) SB3's Huber loss (smooth L1,
    δ = 1) of the difference, averaged over the batch. Wrong answers the check rejects: the square error of
    Eq. 3 (the paper's, not SB3's), bootstrapping after a collision, max over Q(s, ·) instead of the action
    taken, and the online net in the target (`q` has no s' column here, which is why the batch gives
    `q_next_target`). Ask students why SB3 uses Huber: large TD errors early in training would otherwise give
    huge gradients.
  solution: |
    def my_dqn_loss(q, q_next_target, actions, rewards, dones, gamma):
        """Mean Huber loss between Q(s, a) of the online net and the target net's TD target (a float)."""
        q_sa = q[np.arange(len(actions)), actions]                               # Q_φ(s_b, a_b) of the action taken
        y = rewards + gamma * (1.0 - dones) * q_next_target.max(axis=1)         # TD target; no bootstrap after a collision
        err = q_sa - y
        huber = np.where(np.abs(err) < 1.0, 0.5 * err ** 2, np.abs(err) - 0.5)  # smooth L1, δ = 1, as SB3
        return float(huber.mean())
- exercise: "Exercise C — one step of the ultrasonic filter"
  marker: "def my_filter_step(pings, previous, tolerance):"
  mode: function
  notes: |
    §4.4, steps 3–6 with "previous value = previous output": sort the five pings and take the middle one (the
    median: one or two wild echoes cannot move it), then, if a previous output exists and the median is more
    than the tolerance (0.3 cm) away from it, move only by the tolerance towards the median. The first reading
    (`previous is None`) is the median itself. Mistakes the check rejects: the mean instead of the median (an
    outlier at 400 cm drags it), no clamp at all, and a step of the tolerance away from the median instead of
    towards it. The stuck guard (restart after 30 equal outputs) is the sensor's, not this step's.
  solution: |
    def my_filter_step(pings, previous, tolerance):
        """The filter's output (cm) for one reading of five pings, given the previous output (or None)."""
        ordered = np.sort(np.asarray(pings, dtype=float))  # step 3: sort the pings
        median = float(ordered[len(ordered) // 2])         # the middle one of five is the median
        if previous is None:                               # step 4: no previous value, output the median
            return median
        change = median - previous                         # step 5: how far the median moved
        if abs(change) > tolerance:                        # more than 0.3 cm: move only by the tolerance
            return previous + np.sign(change) * tolerance
        return median                                      # step 6: within the tolerance, take the median
