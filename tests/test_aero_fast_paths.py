"""The fast (compiled) paths of the 2.5D world give **the same results** as the code they replaced.

Two kinds of check:

* whole episodes (ch06 behind SaferSAC's perception wrapper, the raw ch06 env, AeroForest-v0 at ch02's quick
  and full configs, the shipped agents' flights) replayed and compared with ``tests/data/aero_reference.npz``,
  recorded from the code before the speed-up (``tests/data/make_aero_reference.py``); every observation,
  reward, flag and info value must be bit-identical;
* each fast path against its reference computation, kept in the package (``navlab.envs.aero.reference``:
  ``*_numpy``; ``navlab.agents.safersac.perception``: ``*_reference``), on many random worlds, poses,
  commands and images: ``np.array_equal`` for everything, floats included. No float differs at all: the
  kernels perform the same IEEE operations in the same order (see ``navlab.envs.aero._fast``), so no
  tolerance is needed anywhere.
"""

from __future__ import annotations

import copy
import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from navlab.envs.aero import (DepthCamera, DepthNoise, Lidar, Terrain, Vehicle, VehicleParams, World, forest,
                              random_world)
from navlab.envs.aero import sensors
from navlab.envs.aero.ch06 import Ch06Params, make_world
from navlab.envs.aero.reference import (poisson_disk_numpy, render_batch_numpy, scan_batch_numpy,
                                        surface_distance_numpy, vehicle_step_numpy)
from navlab.envs.aero.world import poisson_disk

DATA = Path(__file__).parent / "data"


def _generator():
    spec = importlib.util.spec_from_file_location("make_aero_reference", DATA / "make_aero_reference.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


GEN = _generator()


@pytest.fixture(scope="module")
def ref():
    with np.load(DATA / "aero_reference.npz") as d:
        return {k: d[k] for k in d.files}


def _same(got: dict, ref: dict, prefix: str) -> None:
    for k, v in got.items():
        want = ref[f"{prefix}_{k}"]
        assert v.shape == want.shape, f"{prefix}_{k}: shape {v.shape} != recorded {want.shape}"
        assert np.array_equal(v, want), f"{prefix}_{k} differs from the recorded run at {np.argwhere(v != want)[:5]}"


# ---------------------------------------------------------------------------------------------- episodes
@pytest.mark.parametrize("name,detector,full,seed", [("quick_semantic", "semantic", False, 1000),
                                                     ("quick_udepth", "udepth", False, 1010),
                                                     ("full_semantic", "semantic", True, 1020)])
def test_ch06_episodes_behind_the_perception_wrapper_match_the_recording(ref, name, detector, full, seed):
    got = GEN.run_ch06(GEN.ch06_env(detector, full), GEN.CH06_STEPS[name], seed)
    _same(got, ref, f"ch06_{name}")


def test_ch06_raw_observations_match_the_recording(ref):
    from navlab.envs.aero.ch06 import SaferSACNavEnv

    got = GEN.run_ch06_raw(SaferSACNavEnv(GEN.ch06_params()), GEN.CH06_STEPS["raw"], 2000)
    _same(got, ref, "ch06_raw")


@pytest.mark.parametrize("budget", ["quick", "full"])
def test_ch02_episodes_match_the_recording(ref, budget):
    got = GEN.run_ch02(GEN.ch02_env(budget == "full"), GEN.CH02_STEPS[budget], 3000, store_obs=budget == "quick")
    _same(got, ref, f"ch02_{budget}")


def test_recorded_envs_are_the_chapters_configs():
    """The recording builds its envs from spelled-out parameters: they are the experiments' (quick and full)."""
    from navlab.experiments import ch02, ch06

    for budget, full in (("quick", False), ("full", True)):
        for agent in ("safersac", "safersac_wo_si"):
            spec = ch06.AGENTS[agent]
            assert ch06.env_params_for(spec, ch06.CONFIG(budget), "map2") == GEN.ch06_params(full)
            made = ch06.make_env(spec, ch06.CONFIG(budget), "map2")
            assert made.detector == GEN.ch06_env(spec.detector, full).detector
        assert ch02.env_params_for(budget) == GEN.ch02_env(full).params


def _replay(env, actions, reset):
    """Fly recorded ``actions`` open loop; the observations met and the rewards (the env alone: exact)."""
    obs, _ = reset(env, 0)
    seen, rewards, k = [], [], 1
    for a in actions:
        seen.append(obs)
        obs, r, term, trunc, _ = env.step(a)
        rewards.append(r)
        if term or trunc:
            obs, _ = reset(env, k)
            k += 1
    return seen, np.array(rewards, float)


def test_shipped_agents_load_and_fly_as_recorded(ref):
    """``data/pretrained/ch06/safersac_s0`` and ``ch02/dqn_seed0`` pass their env-parameter check, the env gives
    the recorded rewards along the recorded actions (exactly), and the agent picks those actions again.

    The agent part is held to a bound, not bit for bit: its policy is a float32 network whose matrix products
    PyTorch's MKL rounds differently on different CPUs (``MKL_CBWR=COMPATIBLE`` shows it here; see
    ``ch04.CACHE_TOLERANCE``), so a closed-loop flight could part from the recording on another CPU. The
    SaferSAC actions agree within 1e-4 (a float32 network's last bits, amplified by the tanh and AASP's
    mapping, are ~1e-6); DQN's greedy action is the same wherever its two best Q-values differ by > 1e-4.
    """
    from navlab.experiments import ch02, ch06
    from navlab.pretrained import load_pretrained

    spec, cfg = ch06.AGENTS["safersac"], ch06.CONFIG("quick")
    model = load_pretrained("ch06", "safersac_s0", ch06.recorded_env_params(spec, cfg), source="shipped")
    acts = ref["agent_ch06_actions"]
    seen, rewards = _replay(GEN.ch06_env("semantic"), acts,
                            lambda e, k: e.reset(seed=ch06.EVAL_SEED) if k == 0 else e.reset())
    assert np.array_equal(rewards, ref["agent_ch06_reward"])
    again = np.array([model.predict(o, deterministic=True)[0] for o in seen])
    np.testing.assert_allclose(again, acts, rtol=0, atol=1e-4)

    model2 = load_pretrained("ch02", "dqn_seed0", ch02.env_params_for("quick").to_dict(), source="shipped")
    acts2 = ref["agent_ch02_actions"]
    seen2, rewards2 = _replay(GEN.ch02_env(), [int(a) for a in acts2], lambda e, k: e.reset(options={"start": k}))
    assert np.array_equal(rewards2, ref["agent_ch02_reward"])
    import torch

    with torch.no_grad():
        q = np.stack([model2.q_net(model2.policy.obs_to_tensor(o)[0]).numpy()[0] for o in seen2])
    top2 = np.sort(q, axis=1)[:, -2:]
    clear = (top2[:, 1] - top2[:, 0]) > 1e-4
    assert clear.mean() > 0.9  # the bound exempts only near-ties
    assert np.array_equal(q.argmax(axis=1)[clear], acts2[clear])


# ---------------------------------------------------------------------------------------------- sensors
def _world(kind: int, rng: np.random.Generator, seed: int) -> World:
    if kind == 0:
        return random_world(rng, int(rng.integers(0, 20)), int(rng.integers(0, 8)), 20, moving=bool(seed % 2))
    if kind == 1:
        return forest(seed)
    if kind == 2:
        return make_world(Ch06Params(scale=0.4))
    w = random_world(rng, 10, 4, 16)
    w.terrain = Terrain(amplitude=rng.uniform(0.2, 1.5), wavelength=rng.uniform(8, 30))
    return w


def _frames_equal(a, b) -> None:
    for f in ("planar", "perspective", "instance", "classes"):
        x, y = getattr(a, f), getattr(b, f)
        assert (x is None) == (y is None), f
        if x is not None:
            assert x.dtype == y.dtype and np.array_equal(x, y), f


@pytest.mark.parametrize("seed", range(24))
def test_camera_equals_numpy_reference(seed):
    rng = np.random.default_rng(seed)
    world = _world(seed % 4, rng, seed)
    cam = DepthCamera(int(rng.integers(1, 80)), int(rng.integers(1, 48)), rng.uniform(20, 170), rng.uniform(4, 40),
                      noise=DepthNoise() if seed % 2 else None, mount_height=rng.uniform(0, 0.6))
    for _ in range(8):
        pos = np.array([rng.uniform(-14, 14), rng.uniform(-14, 14), rng.uniform(-0.5, 14)])
        yaw = np.array([rng.uniform(-7, 7)])
        got = cam.render_batch([world], pos[None], yaw, np.random.default_rng(seed), classes=bool(seed % 3))
        want = render_batch_numpy(cam, [world], pos[None], yaw, np.random.default_rng(seed), classes=bool(seed % 3))
        _frames_equal(got, want)


@pytest.mark.parametrize("seed", range(4))
def test_camera_batch_of_worlds_equals_numpy_reference(seed):
    rng = np.random.default_rng(50 + seed)
    worlds = [_world(k % 4, rng, 50 + seed + k) for k in range(7)]
    cam = DepthCamera(48, 27, 90, 25, noise=DepthNoise() if seed % 2 else None)
    pos = np.column_stack([rng.uniform(-8, 8, 7), rng.uniform(-8, 8, 7), rng.uniform(0.5, 9, 7)])
    yaws = rng.uniform(-math.pi, math.pi, 7)
    _frames_equal(cam.render_batch(worlds, pos, yaws, np.random.default_rng(1)),
                  render_batch_numpy(cam, worlds, pos, yaws, np.random.default_rng(1)))


def test_field_of_view_boundary_falls_back_to_numpy(monkeypatch):
    """Obstacles near the field of view's edge are culled by the reference's numpy code: widen the band so that
    every obstacle in range takes that path, and the frames are still the reference's."""
    calls = []
    real = sensors._cull_mask

    def spy(*a, **k):
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(sensors, "_cull_mask", spy)
    monkeypatch.setattr(sensors, "_FOV_BAND", 10.0)
    for seed in range(5):
        rng = np.random.default_rng(70 + seed)
        world = random_world(rng, 15, 5, 20)
        cam = DepthCamera(40, 22, rng.uniform(40, 120), 20)
        pos, yaw = np.array([[rng.uniform(-3, 3), rng.uniform(-3, 3), 2.0]]), np.array([rng.uniform(-3, 3)])
        _frames_equal(cam.render_batch([world], pos, yaw), render_batch_numpy(cam, [world], pos, yaw))
    assert calls, "the numpy cull was not used"


@pytest.mark.parametrize("seed", range(12))
def test_lidar_equals_numpy_reference(seed):
    rng = np.random.default_rng(200 + seed)
    world = _world(seed % 4, rng, 200 + seed)
    lidar = Lidar(int(rng.choice([8, 64, 128])), float(rng.choice([60, 120, 180, 270, 360])), rng.uniform(3, 25), 8)
    for _ in range(6):
        pos = np.array([[rng.uniform(-14, 14), rng.uniform(-14, 14), rng.uniform(0.2, 10)]])
        yaw = np.array([rng.uniform(-7, 7)])
        r1, i1 = lidar.scan_batch([world], pos, yaw)
        r2, i2 = scan_batch_numpy(lidar, [world], pos, yaw)
        assert np.array_equal(r1, r2) and np.array_equal(i1, i2) and i1.dtype == i2.dtype


def test_numpy_and_compiled_math_agree_where_the_kernels_rely_on_it():
    """The kernels call numba's (the C library's) hypot, sqrt, cos and sin where the reference called numpy's;
    they agree bit for bit here (unlike numpy's SIMD arctan2, arcsin and exp, which the kernels never replace)."""
    from numba import njit

    @njit
    def elementwise(x, y):
        out = np.empty((4, len(x)))
        for i in range(len(x)):
            out[0, i], out[1, i] = math.hypot(x[i], y[i]), math.sqrt(abs(x[i]))
            out[2, i], out[3, i] = math.cos(x[i]), math.sin(x[i])
        return out

    rng = np.random.default_rng(0)
    x, y = rng.uniform(-60, 60, 50000), rng.uniform(-60, 60, 50000)
    got = elementwise(x, y)
    assert np.array_equal(got[0], np.hypot(x, y)) and np.array_equal(got[1], np.sqrt(np.abs(x)))
    assert np.array_equal(got[2], np.cos(x)) and np.array_equal(got[3], np.sin(x))


# ---------------------------------------------------------------------------------------------- world, vehicle
@pytest.mark.parametrize("seed", range(16))
def test_surface_distance_equals_numpy_reference(seed):
    rng = np.random.default_rng(300 + seed)
    world = _world(seed % 4, rng, 300 + seed)
    for _ in range(200):
        p = (rng.uniform(-25, 25), rng.uniform(-25, 25), rng.uniform(-1, 22))
        assert world.surface_distance(*p) == surface_distance_numpy(world, *p)


@pytest.mark.parametrize("seed", range(40))
def test_vehicle_step_equals_numpy_reference(seed):
    """Random commands and step lengths; moving, bouncing cylinders (small bounds), the ceiling, collisions."""
    rng = np.random.default_rng(400 + seed)
    kind = seed % 5
    if kind == 4:
        world = None
    else:
        world = _world(kind, rng, 400 + seed)
        if kind == 0:  # tight bounds: the moving cylinders bounce often
            world = World(world.cylinders, world.boxes, velocities=rng.normal(0, 3, (world.n_cylinders, 2)),
                          bounds=(-9, 9, -9, 9))
    w2 = None if world is None else world.copy()
    vp = VehicleParams(tau=float(rng.choice([0.0, 0.3, 1.0])), safety_radius=rng.uniform(0.05, 0.6),
                       z_max=rng.uniform(3, 12), max_substep=None if seed % 3 else rng.uniform(0.02, 0.3))
    v1 = Vehicle(rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(0.5, 9), rng.uniform(-3, 3), rng.uniform(-2, 5),
                 rng.uniform(-2, 2), rng.uniform(-1, 1), params=vp)
    v2 = copy.deepcopy(v1)
    for _ in range(30):
        cmd = (rng.uniform(-7, 7), rng.uniform(-3, 3), rng.uniform(-3, 3))
        dt, move = rng.uniform(0.02, 1.2), bool(rng.integers(2))
        r1, r2 = v1.step(cmd, dt, world, move), vehicle_step_numpy(v2, cmd, dt, w2, move)
        assert r1 == r2
        assert np.array_equal(v1.state(), v2.state())
        if world is not None:
            assert np.array_equal(world.cylinders, w2.cylinders) and np.array_equal(world.velocities, w2.velocities)
            assert world.time == w2.time
        if r1.collided:
            v1.z = v2.z = rng.uniform(0.5, 9)  # carry on from a fresh height (may still be inside an obstacle)


@pytest.mark.parametrize("seed", range(60))
def test_poisson_disk_equals_numpy_reference_and_leaves_the_generator_alike(seed):
    rng = np.random.default_rng(seed)
    x, y = sorted(rng.uniform(-40, 40, 2)), sorted(rng.uniform(-40, 40, 2))
    bounds = (x[0], x[1] + 0.5, y[0], y[1] + 0.5)
    args = (bounds, rng.uniform(0.3, 8), int(rng.integers(1, 40)), None if seed % 3 else int(rng.integers(1, 300)))
    g1, g2 = np.random.default_rng(1000 + seed), np.random.default_rng(1000 + seed)
    assert np.array_equal(poisson_disk(g1, *args), poisson_disk_numpy(g2, *args))
    assert g1.bit_generator.state == g2.bit_generator.state


def test_forests_equal_numpy_reference():
    from navlab.envs.aero import world as world_mod

    for seed in range(10):
        a = forest(seed)
        orig = world_mod.poisson_disk
        try:
            world_mod.poisson_disk = poisson_disk_numpy
            b = forest(seed)
        finally:
            world_mod.poisson_disk = orig
        assert a.to_dict() == b.to_dict()


def test_depth_noise_equals_numpy_reference_and_draws_alike():
    from navlab.envs.aero.reference import depth_noise_numpy

    for seed in range(40):
        rng = np.random.default_rng(seed)
        shape = (int(rng.integers(1, 4)), int(rng.integers(1, 40)), int(rng.integers(1, 70)))
        d = rng.uniform(0, 30, shape)
        d[rng.random(shape) < 0.3] = 30.0
        d = d[0] if seed % 2 else d
        noise = DepthNoise(p_flying=float(rng.choice([0.0, 0.5, 1.0])), p_dropout=float(rng.choice([0.0, 0.01, 0.3])),
                           edge_jump=rng.uniform(0.1, 3), sigma2=rng.uniform(0, 0.01))
        g1, g2 = np.random.default_rng(seed), np.random.default_rng(seed)
        a, b = noise.apply(d, g1, 30.0), depth_noise_numpy(noise, d, g2, 30.0)
        assert a.shape == b.shape and np.array_equal(a, b)
        assert g1.bit_generator.state == g2.bit_generator.state


def test_clip_scalar_is_numpys_scalar_clip_bit_for_bit():
    from navlab.envs.aero.vehicle import clip_scalar

    values = [-0.0, 0.0, 1.0, -1.0, 0.5, 2.0, math.nan, math.inf, -math.inf, 1e-300, -1e-300, 3, -3, 0,
              np.float64(-0.0), np.float64(0.7), np.float64(5.0), -2.5, 2.5, np.float32(2.5)]
    bounds = [(0.0, 1.0), (-1, 1), (-0.0, 0.0), (0, 1), (-2.5, 2.5), (-0.0, 1.0), (0.0, -0.0), (-1.0, -0.0),
              (-math.radians(120), math.radians(120))]
    for x in values + list(np.random.default_rng(0).normal(0, 3, 300)):
        for lo, hi in bounds:
            got, want = clip_scalar(x, lo, hi), float(np.clip(x, lo, hi))
            assert type(got) is float
            same_zero_sign = math.copysign(1, got) == math.copysign(1, want)
            assert (math.isnan(got) and math.isnan(want)) or (got == want and same_zero_sign)


# ---------------------------------------------------------------------------------------------- AeroForest-v0
def test_cell_free_share_and_observation_bytes_equal_numpy_reference():
    from navlab.envs.aero import AeroForestEnv
    from navlab.envs.aero.forest_flight import cell_free_share
    from navlab.envs.aero.reference import cell_free_share_numpy, depth_to_obs_numpy

    env = AeroForestEnv()
    for seed in range(60):
        rng = np.random.default_rng(seed)
        H, W = int(rng.integers(1, 200)), int(rng.integers(1, 330))
        d = rng.uniform(-1, 25, (H, W))
        d[rng.random((H, W)) < 0.2] = 6.0  # exactly at far_m
        grid = int(rng.integers(1, min(8, H, W) + 1))
        assert np.array_equal(cell_free_share(d, 6.0, grid), cell_free_share_numpy(d, 6.0, grid))
        halves = (np.arange(H * W).reshape(H, W) % 256 + 0.5) * 20.0 / 255.0  # rounding ties
        for x in (d, halves):
            assert np.array_equal(env.depth_to_obs(x), depth_to_obs_numpy(x, 20.0))


# ---------------------------------------------------------------------------------------------- perception
def _frames(n_steps: int, scale: float, seed: int):
    from navlab.envs.aero.ch06 import SaferSACNavEnv

    env = SaferSACNavEnv(Ch06Params(level="map2", scale=scale))
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(n_steps):
        yield obs
        obs, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
        if term or trunc:
            obs, _ = env.reset()


def _same_detections(a, b) -> None:
    import dataclasses

    assert len(a) == len(b)
    for x, y in zip(a, b):
        for f in dataclasses.fields(x):
            u, v = getattr(x, f.name), getattr(y, f.name)
            if isinstance(u, np.ndarray):
                assert u.dtype == v.dtype and np.array_equal(u, v), f.name
            else:
                assert type(u) is type(v) and u == v, f.name


@pytest.mark.parametrize("scale,seed", [(0.4, 0), (1.0, 1), (0.4, 2)])
def test_detectors_equal_their_references_on_rendered_frames(scale, seed):
    from navlab.agents.safersac.perception import (CameraIntrinsics, detect_semantic, detect_semantic_reference,
                                                   detect_udepth, detect_udepth_reference)

    cam = CameraIntrinsics.from_fov(64, 36, 90.0, 30.0)
    n = 0
    for obs in _frames(120, scale, seed):
        for robust in (True, False):
            args = (obs["planar"], obs["perspective"], obs["segmentation"], cam)
            got = detect_semantic(*args, robust=robust)
            _same_detections(got, detect_semantic_reference(*args, robust=robust))
            n += len(got)
            kw = dict(camera_height=float(obs["pose"][2]), robust=robust)
            _same_detections(detect_udepth(*args[:2], cam, **kw), detect_udepth_reference(*args[:2], cam, **kw))
    assert n > 50  # the frames do show obstacles


@pytest.mark.parametrize("seed", range(20))
def test_detectors_equal_their_references_on_synthetic_images(seed):
    """Random blocky segmentations (several parts per id, touching ids, specks below min_pixels), dropouts,
    pixels at the range limit, other image sizes and parameters."""
    from navlab.agents.safersac.perception import (CameraIntrinsics, detect_semantic, detect_semantic_reference,
                                                   detect_udepth, detect_udepth_reference)

    rng = np.random.default_rng(500 + seed)
    H, W = int(rng.integers(4, 50)), int(rng.integers(4, 80))
    cam = CameraIntrinsics.from_fov(W, H, rng.uniform(50, 120), rng.uniform(10, 40))
    seg = rng.integers(-1, 6, (max(H // 4, 1), max(W // 4, 1))).repeat(4, 0).repeat(4, 1)[:H, :W]
    seg = np.pad(seg, ((0, H - seg.shape[0]), (0, W - seg.shape[1])), constant_values=-1).astype(np.int32)
    seg[rng.random((H, W)) < 0.05] = rng.integers(0, 9)
    planar = rng.uniform(0.5, cam.max_range, (H, W)) * (1 + 0.1 * seg)
    planar[rng.random((H, W)) < 0.05] = 0.0
    lateral = rng.uniform(1.0, 1.4, (H, W))
    perspective = np.minimum(planar * lateral, cam.max_range)
    perspective[rng.random((H, W)) < 0.05] = cam.max_range
    for robust in (True, False):
        for min_pixels in (1, 3, 7):
            args = (planar.astype(np.float32), perspective.astype(np.float32), seg, cam)
            kw = dict(robust=robust, min_pixels=min_pixels)
            _same_detections(detect_semantic(*args, **kw), detect_semantic_reference(*args, **kw))
            kw2 = dict(kw, camera_height=rng.uniform(1, 6) if seed % 2 else None, median=int(rng.choice([1, 3])),
                       bin_size=rng.uniform(0.3, 1.0))
            _same_detections(detect_udepth(*args[:2], cam, **kw2), detect_udepth_reference(*args[:2], cam, **kw2))


def test_iqr_mad_kernel_equals_the_filter():
    from navlab.agents.safersac._perception_kernels import iqr_mad_keep
    from navlab.agents.safersac.perception import iqr_mad_filter

    for seed in range(400):
        rng = np.random.default_rng(seed)
        n = int(rng.integers(0, 300))
        d = [rng.normal(10, 2, n), rng.integers(0, 5, n).astype(float),
             np.r_[rng.normal(5, 0.01, n), rng.uniform(0, 100, n // 10)], np.round(rng.normal(7, 1, n), 1)][seed % 4]
        keep = np.empty(len(d), bool)
        iqr_mad_keep(d, 3.0, 3.0, 0.15, keep)
        assert np.array_equal(keep, iqr_mad_filter(d))


def test_order_statistics_of_the_filter_equal_numpys():
    """The IQR + MAD filter's percentiles, medians and MAD, value by value (a 1-ulp difference in a fence would
    rarely flip a pixel, so the mask test above could miss it; these cannot)."""
    from navlab.agents.safersac._perception_kernels import _kth_deviation, _median_sorted, _percentile, _sorted

    for seed in range(300):
        rng = np.random.default_rng(seed)
        n = int(rng.integers(1, 400))
        d = [rng.normal(10, 2, n), rng.integers(0, 5, n).astype(float), rng.uniform(0.1, 30, n),
             np.round(rng.normal(7, 1, n), 2)][seed % 4]
        s = _sorted(d)
        assert np.array_equal(s, np.sort(d))
        q1, q3 = np.percentile(d, [25, 75])
        assert _percentile(s, 0.25) == q1 and _percentile(s, 0.75) == q3
        med = np.median(d)
        assert _median_sorted(s) == med
        dev = np.sort(np.abs(d - med))
        assert np.array_equal([_kth_deviation(s, 0, n, med, k) for k in range(n)], dev)
        want = float(np.median(np.abs(d - med)))
        got = (_kth_deviation(s, 0, n, med, (n - 1) // 2) / 1 if n % 2 else
               (_kth_deviation(s, 0, n, med, n // 2 - 1) + _kth_deviation(s, 0, n, med, n // 2)) / 2)
        assert got == want
