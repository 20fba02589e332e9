# Worked solutions of notebooks/06_safersac.ipynb (instructors only); see 01_*.yml.
- exercise: "Exercise 1 — SAC's soft critic target"
  marker: "target = None"
  mode: line
  notes: |
    y = r + (1 − d)·γ·(min(Q̄₁(s′, a′), Q̄₂(s′, a′)) − α·log π(a′|s′)), with a′ drawn from the **current**
    policy at s′ (the batch holds that draw and its log-probability, so the answer is deterministic) and Q̄
    the target critics. Three ideas in one line: the minimum of the twin critics counters the overestimation a
    single max-based target has (as in TD3); −α·log π adds the entropy bonus of the next step to the value
    (the "soft" value, so log π enters with a minus sign and α = `ent_coef`); (1 − d) stops the bootstrap at a
    terminal step. Everything is already (B, 1), so it broadcasts without reshaping. Wrong answers the check
    rejects: no entropy term, Q1 only, done ignored, +α·log π.
  solution: |
    soft_value = np.minimum(batch["q1_next"], batch["q2_next"]) - batch["ent_coef"] * batch["next_log_prob"]  # V̄(s′) = min Q̄ − α log π
    target = batch["rewards"] + batch["gamma"] * (1.0 - batch["dones"]) * soft_value  # no bootstrap after a terminal step
- exercise: "Exercise 2 — AASP in closed form"
  marker: "def my_bounds(d_min, rho_left, rho_right, theta_obs, dt, v_base=(0.5, 5.0), omega_base=math.pi / 6):"
  mode: function
  notes: |
    In the paper's symbols, as below: θ_obs is the notebook's d_obs, ε its d_safe, J its J_AASP.
    Eq. 9 maximises J = (r_v + r_ψ)·φ with φ = 1 − d_min/θ_obs. Every term is **linear** in the unknowns
    (v_max, ω_min, ω_max), so each unknown goes to the end of its interval that its coefficient in J favours:
    the coefficient of v_max is −φ/v_base,max ≤ 0, so v_max drops to its floor 0.5·v_base,max (2.5 m/s with
    the chapter's box; the displacement constraint v_max ≤ (d_min − ε)/Δt is an upper bound and never binds
    there). Eq. 8 puts **one** yaw bound in J: ω_min (coefficient −φ/ω_base) when the left zone is freer,
    ρ_left < ρ_right, so ω_min → −2ω_base; otherwise — the tie ρ_left = ρ_right included, the paper's
    "otherwise" — ω_max → 2ω_base. The bound J does not contain is not decided by the optimisation and stays
    at its base value. At d_min ≥ θ_obs, J ≡ 0 (φ = 0 at the tie d_min = θ_obs, and J is defined as 0
    beyond): nothing to optimise, the base box. **Infeasible:** when (d_min − ε)/Δt < 0.5·v_base,max (below
    2.25 m at Δt = 0.5 s with the chapter's box) the displacement bound contradicts v_max's floor and Eq. 9
    has no solution; the paper is silent, the kit returns the least-violating box — the same rule, only the
    displacement constraint broken — so no special branch is needed (and none may raise, nor push v_max
    below its envelope). Everything scales with the base box: the check also uses v ∈ [1, 8], ω_base = π/4,
    so 5.0, 2.5 and π/6 must not be hard-coded. Wrong answers the check rejects: d_min = θ_obs treated as
    active, steering toward the denser side, ρ_left = ρ_right sent to the ω_min branch, the displacement bound
    used as v_max, the default box hard-coded, v_max lowered to (d_min − ε)/Δt where infeasible, raising
    there, and the base box returned there.
  solution: |
    def my_bounds(d_min, rho_left, rho_right, theta_obs, dt, v_base=(0.5, 5.0), omega_base=math.pi / 6):
        """(v_max, ω_min, ω_max) maximising Eq. 9 (paper's signs) for the base box v ∈ v_base, |ω| ≤ omega_base."""
        v_base_max, w_base = v_base[1], omega_base
        phi = 1.0 - d_min / theta_obs            # Eq. 6's weight: 0 at the threshold, → 1 as the obstacle gets close
        if phi <= 0.0:                           # d_min ≥ θ_obs: J ≡ 0, nothing to adapt
            return (v_base_max, -w_base, w_base)
        v_max = 0.5 * v_base_max                 # Eq. 7: J falls as v_max rises → the floor (also where infeasible)
        if rho_left < rho_right:                 # Eq. 8, first branch: J holds ω_min, with coefficient −φ/ω_base
            return (v_max, -2.0 * w_base, w_base)    # ω_min to its lowest (turn hard left); ω_max not in J: base
        return (v_max, -w_base, 2.0 * w_base)    # "otherwise" (ties too): ω_max to its highest; ω_min stays at base
- exercise: "Exercise 3 — ray mapping"
  marker: "mapped = "
  mode: line
  notes: |
    Eq. 10 maps an interval onto another affinely, keeping the action's relative position: centre to centre,
    half-width scaled. Base speed interval [0.5, 5]: c = 2.75, λ = 2.25; adapted [0.5, 2.5]: c^m = 1.5, λ^m = 1.
    4 m/s is 1.25 above c, i.e. 1.25/2.25 = 0.556 of a half-width; mapped: 1.5 + 0.556·1 = 2.056 m/s. Both
    ends map to ends (5 → 2.5, 0.5 → 0.5), so every policy action stays inside the adapted box without
    clipping and the map is a bijection (Eq. 11: log π keeps its gradient). Wrong answers the check rejects
    (it names the first three and otherwise says only the direction and size of the error): proportional
    scaling 4·2.5/5, clipping to 2.5, shifting by 2.5, the base centre kept, the half-width ratio inverted, and
    2.1 (rounded).
  solution: |
    c, lam = (0.5 + 5.0) / 2, (5.0 - 0.5) / 2              # base interval: centre 2.75, half-width 2.25
    c_m, lam_m = (0.5 + 2.5) / 2, (2.5 - 0.5) / 2          # adapted interval [0.5, v_max = 2.5]: 1.5 and 1.0
    mapped = c_m + (lam_m / lam) * (4.0 - c)               # Eq. 10: 2.056 m/s
