"""The RL-IBVS simulator and env of ch05 (Sampedro et al. §4.4.2, §5.3)."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import navlab.envs.servo as S
from navlab.envs.servo import (ENV_ID, CameraParams, ServoEnv, ServoParams, attitude_matrix, bucket_corners,
                               project_corners, project_points, rhomboid_path, roi_error, rotate_state, shaping,
                               stabilise_points, zoh_step)


def test_focal_length_from_the_papers_footprint():
    cam = CameraParams()
    assert cam.focal_px == pytest.approx(192.0)
    # a floor point 2 m to the side at 1.2 m altitude lands on the image edge
    uv, _ = project_points(np.array([[[2.0, 0.0, 0.0]]]), np.array([[0.0, 0.0, 1.2]]), cam)
    assert uv[0, 0, 0] == pytest.approx(640.0)


def test_registered_and_check_env():
    env = gym.make(ENV_ID)
    check_env(env.unwrapped)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (4,) and env.action_space.shape == (2,)
    assert np.allclose(env.action_space.high, 0.5)


def test_corner_geometry_and_image_axes():
    p = ServoParams()
    c = bucket_corners(np.zeros((1, 2)), p)[0]
    assert np.allclose(np.abs(c[:, :2]), 0.25) and np.allclose(c[:, 2], 0.3)
    # the bucket to the world +x and +y of the vehicle appears right (u up) and top (v down) of centre
    uv = S.project_corners(np.zeros((1, 2)), np.array([[0.5, 0.4]]), p)[0].mean(0)
    assert uv[0] > 320 and uv[1] < 240
    assert uv[0] - 320 == pytest.approx(0.5 * p.px_per_m)


def test_zoh_matches_fine_integration():
    pos, vel, u = np.array([[0.1, -0.2]]), np.array([[0.3, 0.0]]), np.array([[-0.5, 0.4]])
    p1, v1 = zoh_step(pos, vel, u, 0.05, 0.3)
    pp, vv, h = pos.copy(), vel.copy(), 1e-5
    for _ in range(5000):
        pp, vv = pp + h * vv, vv + h * (u - vv) / 0.3
    np.testing.assert_allclose(p1, pp, atol=1e-6)
    np.testing.assert_allclose(v1, vv, atol=1e-5)


def test_eq8_stabilisation_undoes_roll_and_pitch():
    p = ServoParams()
    pts = bucket_corners(np.array([[0.4, -0.3]]), p)
    cam = np.array([[0.1, 0.2, p.altitude]])
    level, _ = project_points(pts, cam, p.camera)
    roll, pitch = 0.12, -0.08
    tilted, _ = project_points(pts, cam, p.camera, attitude_matrix(roll, pitch))
    assert np.abs(tilted - level).max() > 5  # the tilt moves the ROI by many pixels
    np.testing.assert_allclose(stabilise_points(tilted, p.camera, roll, pitch), level, atol=1e-9)
    wrong = stabilise_points(tilted, p.camera, -roll, -pitch)  # the inverse rotation is a plausible slip
    assert np.abs(wrong - level).max() > 5


def test_eq9_yaw_rotation_recovers_the_yaw_zero_error():
    p = ServoParams()
    pts = bucket_corners(np.array([[0.5, 0.2]]), p)
    cam = np.array([[0.0, 0.0, p.altitude]])
    centre = np.array(p.camera.principal_point)
    e0 = project_points(pts, cam, p.camera)[0].mean(1)[0] - centre
    yaw = 0.7
    e_yaw = project_points(pts, cam, p.camera, attitude_matrix(0, 0, yaw))[0].mean(1)[0] - centre
    np.testing.assert_allclose(rotate_state(np.concatenate([e_yaw, e_yaw]), yaw), np.concatenate([e0, e0]), atol=1e-9)
    assert np.abs(rotate_state(e_yaw, -yaw) - e0).max() > 10  # the opposite rotation is wrong
    with pytest.raises(ValueError, match="pairs"):
        rotate_state(np.zeros(3), 0.1)


def test_reward_is_eq7_and_telescopes():
    p = ServoParams()
    env = ServoEnv(p)
    env.reset(seed=3)
    total, shaping_prev = 0.0, env._prev_shaping
    first = shaping_prev
    for _ in range(20):
        _, r, term, trunc, info = env.step(np.array([0.1, -0.05]))
        assert r == pytest.approx(info["shaping"] - shaping_prev)
        shaping_prev = info["shaping"]
        total += r
    assert total == pytest.approx(shaping_prev - first)


def _rewards(first_shaping, seed=3, steps=60):
    """Rewards, infos and the reset state's shaping of one episode under a fixed action sequence."""
    env = ServoEnv(ServoParams(first_shaping=first_shaping))
    env.reset(seed=seed)
    assert env.state is not None
    e0 = roi_error(project_corners(env.state.vehicle[None], env.state.target[None], env.params), env.params.camera)
    s0 = float(shaping(e0, np.zeros_like(e0), np.zeros_like(e0), env.params)[0])
    actions = np.random.default_rng(11).uniform(-0.3, 0.3, size=(steps, 2))
    out = [env.step(a) for a in actions]
    return np.array([o[1] for o in out]), np.array([o[0] for o in out]), s0


def test_first_shaping_option_changes_exactly_the_first_reward():
    """Same seed, same actions: the two shaping_{-1} conventions give the same observations and the same
    rewards from step 1 on; r_0 differs by exactly the shaping of the reset state (Eq. 6, de = 0, a = 0)."""
    r_reset, obs_reset, s0 = _rewards("reset_state")
    r_zero, obs_zero, s0_zero = _rewards("zero")
    np.testing.assert_array_equal(obs_reset, obs_zero)
    np.testing.assert_array_equal(r_reset[1:], r_zero[1:])
    assert s0 == s0_zero and s0 < -1.0  # the reset state is off-centre: its shaping is not negligible
    assert r_zero[0] - r_reset[0] == pytest.approx(s0, abs=1e-9)
    # and the default is the reset-state convention (what the shipped agents were trained with)
    r_default, _, _ = _rewards(ServoParams().first_shaping)
    np.testing.assert_array_equal(r_default, r_reset)
    # under "zero" an episode's return telescopes to the last shaping alone
    env = ServoEnv(ServoParams(first_shaping="zero"))
    env.reset(seed=3)
    total, last = 0.0, 0.0
    for _ in range(20):
        _, r, _, _, info = env.step(np.array([0.1, -0.05]))
        total, last = total + r, info["shaping"]
    assert total == pytest.approx(last)


def test_first_shaping_is_validated_and_left_out_of_the_record_at_its_default():
    with pytest.raises(ValueError, match="first_shaping='previous'.*'reset_state', 'zero'"):
        ServoParams(first_shaping="previous")
    # the records of the shipped agents (made before the option) hold no first_shaping: the default must match them
    assert "first_shaping" not in ServoParams().to_dict()
    assert ServoParams(first_shaping="zero").to_dict()["first_shaping"] == "zero"


def test_leaving_the_image_terminates_with_minus_100():
    env = ServoEnv()
    env.reset(seed=0, options={"start": [0.0, 0.9]})  # bucket near the image bottom edge (y = -0.9 m below)
    for _ in range(200):
        _, r, term, trunc, _ = env.step(np.array([0.0, 0.5]))  # fly away from it
        if term:
            assert r == -100.0 and not trunc
            break
    else:
        pytest.fail("never left the image")


def test_truncates_after_400_steps_and_is_deterministic():
    def run(seed):
        env = ServoEnv()
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for k in range(400):
            obs, r, term, trunc, _ = env.step(np.zeros(2))
            out.append(obs)
        return np.array(out), trunc, term
    a, trunc, term = run(5)
    b, _, _ = run(5)
    c, _, _ = run(6)
    assert trunc and not term
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a[0], c[0])


def test_observation_is_normalised_error_and_filtered_derivative():
    p = ServoParams()
    env = ServoEnv(p)
    obs, info = env.reset(seed=0, options={"start": [-0.3, 0.2]})
    np.testing.assert_allclose(obs[:2], [0.3 * p.px_per_m / 640, 0.2 * p.px_per_m / 480], rtol=1e-5)
    assert np.allclose(obs[2:], 0)
    obs1, *_ = env.step(np.array([0.5, 0.0]))
    raw = (obs1[:2] - obs[:2]) / p.dt
    a = p.dt / (p.dt + p.de_filter_tau)
    np.testing.assert_allclose(obs1[2:], a * raw, rtol=1e-4, atol=1e-7)


def test_bad_params_are_named():
    with pytest.raises(ValueError, match="tau"):
        ServoParams(tau=0)
    with pytest.raises(TypeError, match="ServoParams"):
        ServoEnv(params={"tau": 1})


def test_rhomboid_path_has_five_stops_at_half_a_metre_per_second():
    p = ServoParams()
    path, stops = rhomboid_path(p)
    assert sorted(set(stops.tolist())) == [-1, 0, 1, 2, 3, 4]
    moving = stops == -1
    speed = np.linalg.norm(np.diff(path, axis=0), axis=1)[moving[1:]] / p.dt
    assert speed.max() <= 0.5 + 1e-9 and speed.mean() > 0.45


def test_render_rgb_array():
    env = ServoEnv(render_mode="rgb_array")
    env.reset(seed=0, options={"start": [0.0, 0.0]})
    img = env.render()
    assert img.dtype == np.uint8 and img.shape == (240, 320, 3)
    assert tuple(img[130, 170]) == (200, 40, 40)  # the bucket's rim, right below the camera
    assert tuple(img[10, 10]) == (200, 200, 200)  # floor
    env.reset(seed=0, options={"start": [0.5, 0.0]})
    assert tuple(env.render()[130, 170]) == (200, 200, 200)  # the bucket moved left in the image
