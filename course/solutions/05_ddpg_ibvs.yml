# Worked solutions of notebooks/05_ddpg_ibvs.ipynb (instructors only); see 01_*.yml.
- exercise: "Exercise 1 — two rows of the interaction matrix"
  marker: "def my_interaction_rows(x, y, Z):"
  mode: cell
  notes: |
    The derivation, for the board. A static point P = (X, Y, Z) seen by a camera with twist (v, ω) moves in
    the camera frame as Ṗ = −v − ω × P, i.e.
    Ẋ = −v_x − ω_y Z + ω_z Y,  Ẏ = −v_y − ω_z X + ω_x Z,  Ż = −v_z − ω_x Y + ω_y X.
    Differentiate x = X/Z: ẋ = Ẋ/Z − X Ż/Z² = (Ẋ − x Ż)/Z. Substitute and use X = xZ, Y = yZ:
    ẋ = −v_x/Z + x v_z/Z + xy ω_x − (1 + x²) ω_y + y ω_z, and likewise
    ẏ = −v_y/Z + y v_z/Z + (1 + y²) ω_x − xy ω_y − x ω_z.
    Read off the coefficients of (v_x, v_y, v_z, ω_x, ω_y, ω_z). Only the translational columns depend on the
    depth Z: this is why IBVS needs a depth estimate of each point (section 3's L̂). Slips the check
    rejects: the sign of the v_z column, the two rotation columns ω_x and ω_y swapped, and 1/Z forgotten.
  solution: |
    def my_interaction_rows(x, y, Z):
        """Rows L_x, L_y (shape (2, 6)) of a point at normalised image coordinates (x, y) and depth Z (m).

        Columns: v_x, v_y, v_z (m/s) then ω_x, ω_y, ω_z (rad/s) of the camera twist.
        """
        L_x = [-1.0 / Z, 0.0, x / Z, x * y, -(1.0 + x * x), y]  # ẋ = (Ẋ − x·Ż)/Z with Ṗ = −v − ω × P
        L_y = [0.0, -1.0 / Z, y / Z, 1.0 + y * y, -x * y, -x]   # ẏ = (Ẏ − y·Ż)/Z
        return np.array([L_x, L_y])
- exercise: "Exercise 2 — DDPG's critic target"
  marker: "def my_critic_target(model, rewards, next_obs, dones):"
  mode: cell
  notes: |
    y = r + γ (1 − d) Q_φ̄(s′, μ_θ̄(s′)) (the paper's Q′, μ′): both networks are the **target** copies (`actor_target`,
    `critic_target`), which trail the learned ones (soft update τ = 0.001) so that the regression target does not move
    with every gradient step. The actor's output is a tanh in [−1, 1], the scale on which the critic was
    trained, so it goes into the critic unchanged (do not rescale it to ±0.5 m/s). SB3 builds DDPG from TD3
    with a single critic, so `critic_target` returns a tuple of one (n, 1) tensor; taking the minimum over the
    tuple is what TD3 does with two and is harmless with one. No gradients are needed: `torch.no_grad()`.
    Mistakes the check rejects: the online networks (`model.actor`, `model.critic`) and bootstrapping after a
    terminal transition.
  solution: |
    def my_critic_target(model, rewards, next_obs, dones):
        """DDPG's regression target y = r + γ(1 − d)·Q_φ̄(s′, μ_θ̄(s′)), shape (n,)."""
        with torch.no_grad():                                     # a target, not something to differentiate
            s_next = torch.as_tensor(np.asarray(next_obs, dtype=np.float32))
            a_next = model.actor_target(s_next)                   # μ_θ̄(s′): tanh action in [−1, 1]
            q_next = torch.cat(model.critic_target(s_next, a_next), dim=1).min(dim=1).values.numpy()  # Q_φ̄(s′, μ_θ̄(s′))
        return np.asarray(rewards, dtype=float) + model.gamma * (1.0 - np.asarray(dones, dtype=float)) * q_next
