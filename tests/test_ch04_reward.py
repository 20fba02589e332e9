"""reward_terms (Eqs. 9-12) and the weights dataclass."""

import numpy as np
import pytest

from navlab.envs.usv import GAMMA_OA_GRID, GAMMA_TC_GRID, RewardConfig, RewardConfigError, grid_names, reward_terms


def test_target_course_term_eq10():
    cfg = RewardConfig(gamma_tc=0.1, delta=5)
    assert reward_terms(0.0, [], cfg).target_course == pytest.approx(0.1)
    assert reward_terms(np.pi, [], cfg).target_course == pytest.approx(0.1 * np.exp(-5))
    chi = np.pi / 2
    assert reward_terms(chi, [], cfg).target_course == pytest.approx(0.1 * np.exp(5 * (0.5 - 1)))


def test_obstacle_term_eq11_sums_over_obstacles():
    cfg = RewardConfig(gamma_oa=5.0, beta=25.0)
    r = reward_terms(0.0, [25.0, 50.0, np.inf], cfg).obstacle_avoidance
    assert r == pytest.approx(-5 * (np.exp(-1) + np.exp(-16)))
    assert reward_terms(0.0, [0.0], cfg).obstacle_avoidance == pytest.approx(-5.0)
    assert reward_terms(0.0, [], cfg).obstacle_avoidance == 0.0


def test_terminal_term_eq12():
    cfg = RewardConfig()
    assert reward_terms(0, [], cfg, outcome="target_reached").terminal == 20
    assert reward_terms(0, [], cfg, outcome="collision").terminal == -20
    assert reward_terms(0, [], cfg, outcome="exited_workspace").terminal == -20
    assert reward_terms(0, [], cfg, outcome="step_limit").terminal == 0
    assert reward_terms(0, [], cfg).terminal == 0
    with pytest.raises(ValueError, match="outcome"):
        reward_terms(0, [], cfg, outcome="sunk")


def test_vectorised_shapes_values_and_total():
    cfg = RewardConfig()
    rng = np.random.default_rng(0)
    chi = rng.uniform(-np.pi, np.pi, size=(4, 5))
    d = rng.uniform(0.0, 80.0, size=(4, 5, 2))
    t = reward_terms(chi, d, cfg)
    assert t.target_course.shape == (4, 5) and t.obstacle_avoidance.shape == (4, 5)
    for i, j in ((0, 0), (1, 3), (3, 4)):  # each element is the scalar evaluation of Eqs. 10-11
        one = reward_terms(float(chi[i, j]), d[i, j], cfg)
        assert t.target_course[i, j] == pytest.approx(one.target_course)
        assert t.obstacle_avoidance[i, j] == pytest.approx(one.obstacle_avoidance)
        assert one.obstacle_avoidance == pytest.approx(-cfg.gamma_oa * np.exp(-(d[i, j] / cfg.beta) ** 4).sum())
    assert len(np.unique(np.round(t.target_course, 12))) == 20  # not one value broadcast
    won = reward_terms(chi, d, cfg, outcome="target_reached")
    np.testing.assert_allclose(won.total, t.target_course + t.obstacle_avoidance + cfg.gamma_te)


def test_larger_beta_penalises_from_further_away():
    near = reward_terms(0, [30.0], RewardConfig(beta=10)).obstacle_avoidance
    far = reward_terms(0, [30.0], RewardConfig(beta=40)).obstacle_avoidance
    assert far < near < 0


@pytest.mark.parametrize("field", ["gamma_oa", "gamma_tc", "delta", "gamma_te", "gamma_tf", "tc_full_speed"])
def test_negative_weight_is_rejected_by_name(field):
    with pytest.raises(RewardConfigError, match=field):
        RewardConfig(**{field: -0.1})


@pytest.mark.parametrize("beta", [0.0, -3.0])
def test_beta_must_be_positive(beta):
    with pytest.raises(RewardConfigError, match="beta"):
        RewardConfig(beta=beta)


@pytest.mark.parametrize("field", ["gamma_oa", "gamma_tc", "delta", "beta", "gamma_te", "gamma_tf",
                                   "tc_full_speed"])
@pytest.mark.parametrize("value", [float("nan"), float("inf"), "1.0", None])
def test_non_finite_or_non_numeric_weight_rejected_by_name(field, value):
    with pytest.raises(RewardConfigError, match=f"{field}.*finite"):
        RewardConfig(**{field: value})


def test_negative_distance_rejected():
    with pytest.raises(ValueError, match="non-negative"):
        reward_terms(0, [-1.0], RewardConfig())


def test_table1_grid():
    names = grid_names()
    assert len(names) == 9 and names[:3] == ["C_1_1", "C_2_1", "C_3_1"]
    c = RewardConfig.from_name("C_3_2")
    assert (c.gamma_oa, c.gamma_tc) == (GAMMA_OA_GRID[2], GAMMA_TC_GRID[1]) == (5.0, 0.05)
    assert (c.delta, c.beta, c.gamma_te, c.gamma_tf) == (5, 25, 20, 20)
    for bad in ("C_4_1", "X_1_1", "C_1", "C_0_1", "C_1_1_junk", "C_2_1_D2", "c_1_1", "C_1_1 ", "", 11, None):
        with pytest.raises(RewardConfigError, match="C_i_j"):
            RewardConfig.from_name(bad)


def test_paper_table1_matches_the_code():
    from navlab.papers import table

    t1 = table("maritime_reward_tradeoffs", "table1")
    for _, row in t1.iterrows():
        c = RewardConfig.from_name(row["name"])
        assert (c.gamma_oa, c.gamma_tc, c.beta, c.delta) == (row.gamma_oa, row.gamma_tc, row.beta, row.delta)


def test_course_reward_scales_with_speed_below_tc_full_speed():
    """chi_T at rest (issue 12): R_TC * min(1, U / tc_full_speed); 0 at rest, Eq. 10 at U >= tc_full_speed."""
    cfg = RewardConfig(gamma_tc=0.1, tc_full_speed=0.2)
    assert cfg.tc_full_speed == RewardConfig().tc_full_speed == 0.2  # the default
    full = 0.1 * np.exp(5 * ((np.cos(0.3) + 1) / 2 - 1))
    speeds = np.array([0.0, 0.05, 0.1, 0.2, 0.5, 2.0])
    r = reward_terms(np.full(6, 0.3), [], cfg, speed=speeds).target_course
    np.testing.assert_allclose(r, full * np.array([0.0, 0.25, 0.5, 1.0, 1.0, 1.0]))
    assert reward_terms(0.3, [], cfg).target_course == pytest.approx(full)  # speed=None: Eq. 10 as written
    old = RewardConfig(gamma_tc=0.1, tc_full_speed=0.0)  # the old behaviour: no scaling
    assert reward_terms(0.3, [], old, speed=0.0).target_course == pytest.approx(full)
    # the other terms do not depend on the speed
    t = reward_terms(0.3, [10.0], cfg, outcome="collision", speed=0.0)
    assert t.obstacle_avoidance == reward_terms(0.3, [10.0], cfg).obstacle_avoidance and t.terminal == -20
    assert RewardConfig.from_name("C_1_3").tc_full_speed == 0.2 and "tc_full_speed" in cfg.as_dict()


@pytest.mark.parametrize("speed", [-0.1, float("nan"), float("inf")])
def test_bad_speed_is_rejected(speed):
    with pytest.raises(ValueError, match="speed"):
        reward_terms(0.0, [], RewardConfig(), speed=speed)
