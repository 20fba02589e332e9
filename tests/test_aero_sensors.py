"""The vectorised depth camera and LiDAR against slow per-ray references, and their conventions."""

import math

import numpy as np
import pytest

from navlab.envs.aero import (CLASS_GROUND, CLASS_MOVING, CLASS_TREE, CLASS_WALL, ID_GROUND, ID_NONE, DepthCamera,
                              DepthNoise, Lidar, Terrain, World, random_world)
from navlab.envs.aero.reference import depth_reference, lidar_reference


def _random_pose(rng):
    return np.array([rng.uniform(-8, 8), rng.uniform(-8, 8), rng.uniform(0.3, 9.0)]), rng.uniform(-math.pi, math.pi)


@pytest.mark.parametrize("seed", range(6))
def test_camera_matches_slow_reference_on_random_worlds(seed):
    rng = np.random.default_rng(seed)
    cam = DepthCamera(16, 9, fov_deg=rng.uniform(60, 120), max_range=rng.uniform(8, 25))
    world = random_world(rng, n_cylinders=15, n_boxes=6, size=20)
    for _ in range(3):
        pos, yaw = _random_pose(rng)
        planar, persp, labels = cam.render(world, pos, yaw)
        p_ref, q_ref, l_ref = depth_reference(world, cam, pos, yaw)
        np.testing.assert_allclose(planar, p_ref, atol=1e-6)
        np.testing.assert_allclose(persp, q_ref, atol=1e-6)
        np.testing.assert_array_equal(labels, l_ref)


@pytest.mark.parametrize("seed", range(6))
def test_lidar_matches_slow_reference_on_random_worlds(seed):
    rng = np.random.default_rng(100 + seed)
    lidar = Lidar(n_rays=64, fov_deg=180, max_range=12.0, n_sectors=32)
    world = random_world(rng, n_cylinders=15, n_boxes=6, size=20)
    for _ in range(3):
        pos, yaw = _random_pose(rng)
        ranges, ids = lidar.scan(world, pos, yaw)
        r_ref, i_ref = lidar_reference(world, lidar, pos, yaw)
        np.testing.assert_allclose(ranges, r_ref, atol=1e-6)
        np.testing.assert_array_equal(ids, i_ref)


def test_terrain_ground_matches_reference():
    rng = np.random.default_rng(3)
    w = random_world(rng, 5, 2, 20)
    w.terrain = Terrain(amplitude=0.8, wavelength=15.0)
    cam = DepthCamera(12, 8, 90, 20)
    pos, yaw = np.array([0.5, -0.3, 2.0]), 0.7
    p, _, lab = cam.render(w, pos, yaw)
    p_ref, _, l_ref = depth_reference(w, cam, pos, yaw)
    np.testing.assert_allclose(p, p_ref, atol=0.02)
    assert (lab == l_ref).mean() > 0.95


def test_one_cylinder_geometry_and_conventions():
    w = World(cylinders=[(10.0, 0.0, 1.0, 5.0)])
    cam = DepthCamera(64, 36, fov_deg=90, max_range=30)
    planar, persp, labels = cam.render(w, (0.0, 0.0, 2.0), 0.0)
    H, W = planar.shape
    assert planar.shape == persp.shape == labels.shape == (36, 64)
    # the centre pixels see the trunk's surface at ~9 m, labelled with its instance id 1
    assert abs(planar[H // 2, W // 2] - 9.0) < 0.01 and labels[H // 2, W // 2] == 1
    hit = labels != ID_NONE
    np.testing.assert_allclose(persp[hit], (planar * cam.ray_scale)[hit], rtol=1e-12)
    assert np.all(persp[hit] > planar[hit])  # every pixel is off-axis: Euclidean range > z-buffer depth
    # nothing above the horizon beside the trunk: max_range, ID_NONE; the ground fills the bottom rows
    assert planar[0, 0] == persp[0, 0] == 30 and labels[0, 0] == ID_NONE
    assert labels[-1, 0] == ID_GROUND and abs(planar[-1, 0] - 2.0 / -cam.b[-1]) < 1e-9
    # the 5 m trunk: the camera at 2 m sees its top at 9 m only up to the rows below 3 m of rise
    assert labels[0, W // 2] == ID_NONE


def test_left_is_left_and_yaw_turns_the_view():
    w = World(cylinders=[(10.0, 5.0, 1.0, 5.0)])  # to the left of +x (counter-clockwise)
    cam = DepthCamera(64, 36, 90, 30)
    _, _, lab = cam.render(w, (0, 0, 2), 0.0)
    cols = np.flatnonzero((lab == 1).any(axis=0))
    assert cols.max() < 32  # left half of the image
    _, _, lab2 = cam.render(w, (0, 0, 2), math.atan2(5, 10))
    cols2 = np.flatnonzero((lab2 == 1).any(axis=0))
    assert cols2.min() < 32 <= cols2.max()  # now centred


def test_short_obstacle_top_face_and_overflight():
    w = World(boxes=[(6.0, 0.0, 1.0, 3.0, 0.0, 1.0)])  # 1 m high box, front face at x = 5
    cam = DepthCamera(32, 18, 90, 20)
    planar, _, lab = cam.render(w, (0.0, 0.0, 3.0), 0.0)
    seen = lab == 1
    assert seen.any()
    # rows that see the box look down onto its top (z = 1) or its front face
    rows = np.flatnonzero(seen.any(axis=1))
    assert rows.min() > 9  # only rows below the horizon
    v = rows.min()
    s_top = (1.0 - 3.0) / cam.b[v]
    assert planar[v, 16] == pytest.approx(max(5.0, s_top), abs=1e-9)


def test_class_images_and_batch_equals_singles():
    rng = np.random.default_rng(5)
    worlds = [random_world(rng, 10, 3, 20, moving=(k % 2 == 0)) for k in range(5)]
    cam = DepthCamera(16, 9, 90, 15)
    pos = np.column_stack([rng.uniform(-5, 5, 5), rng.uniform(-5, 5, 5), rng.uniform(0.5, 5, 5)])
    yaws = rng.uniform(-3, 3, 5)
    batch = cam.render_batch(worlds, pos, yaws)
    for k, w in enumerate(worlds):
        f = cam.render_frame(w, pos[k], yaws[k])
        np.testing.assert_array_equal(batch.planar[k], f.planar)
        np.testing.assert_array_equal(batch.instance[k], f.instance)
        np.testing.assert_array_equal(f.classes, w.class_image(f.instance))
    assert set(np.unique(batch.classes[0])) <= {0, CLASS_GROUND, CLASS_MOVING, CLASS_WALL}
    assert set(np.unique(batch.classes[1])) <= {0, CLASS_GROUND, CLASS_TREE, CLASS_WALL}


def test_noise_model_is_switchable_and_seeded():
    w = World(cylinders=[(8.0, 0.0, 1.0, 5.0)])
    clean = DepthCamera(32, 18, 90, 20)
    noisy = DepthCamera(32, 18, 90, 20, noise=DepthNoise(p_dropout=0.05))
    p0, q0, _ = clean.render(w, (0, 0, 2), 0.0)
    _, q_norng, _ = noisy.render(w, (0, 0, 2), 0.0)
    np.testing.assert_array_equal(q_norng, q0)  # no rng: no noise
    _, q1, _ = noisy.render(w, (0, 0, 2), 0.0, rng=np.random.default_rng(0))
    _, q2, _ = noisy.render(w, (0, 0, 2), 0.0, rng=np.random.default_rng(0))
    np.testing.assert_array_equal(q1, q2)
    assert not np.array_equal(q1, q0)
    assert (q1 == 0).mean() > 0.01  # dropouts read 0


def test_lidar_sectors_and_order():
    lidar = Lidar(n_rays=128, fov_deg=180, max_range=10, n_sectors=32)
    w = World(cylinders=[(0.0, -4.0, 0.5, 5.0)])  # to the right when looking along +x
    ranges, ids = lidar.scan(w, (0, 0, 2), 0.0)
    sec = lidar.sectors(ranges)
    assert sec.shape == (32,)
    assert np.argmin(sec) < 16 and sec.min() == pytest.approx(3.5, abs=0.01)
    low = World(cylinders=[(0.0, -4.0, 0.5, 1.0)])  # below the LiDAR's plane: unseen
    assert np.all(lidar.scan(low, (0, 0, 2), 0.0)[0] == 10)


def test_bad_sensor_arguments_are_named():
    with pytest.raises(ValueError, match="fov_deg"):
        DepthCamera(16, 9, 180, 10)
    with pytest.raises(ValueError, match="max_range"):
        DepthCamera(16, 9, 90, 0)
    with pytest.raises(ValueError, match="multiple of n_sectors"):
        Lidar(n_rays=100, n_sectors=32)


# ---------------------------------------------------------------------------------------------- colour camera
def test_color_camera_follows_the_depth_cameras_geometry_and_fogs_with_distance():
    from navlab.envs.aero import ColorCamera, DepthCamera
    from navlab.envs.aero.sensors import CLASS_COLOURS, SKY_HORIZON
    from navlab.envs.aero.world import CLASS_NONE, CLASS_TREE, World

    near = World(cylinders=np.array([[4.0, 0.0, 0.5, 10.0]]))
    far = World(cylinders=np.array([[15.0, 0.0, 0.5, 10.0]]))
    cam, depth = ColorCamera(64, 36, 90.0, 20.0), DepthCamera(64, 36, 90.0, 20.0)
    img_near, img_far = cam.render(near, (0.0, 0.0, 3.0), 0.0), cam.render(far, (0.0, 0.0, 3.0), 0.0)
    assert img_near.shape == (36, 64, 3) and img_near.dtype == np.uint8
    frame = depth.render_frame(near, (0.0, 0.0, 3.0), 0.0)
    tree = frame.classes == CLASS_TREE
    assert tree.any()
    # the tree's pixels are where the depth camera sees it, coloured green, and darker when it is farther away
    g = img_near[tree].astype(int)
    assert np.all(g[:, 1] > g[:, 0]) and np.all(g[:, 1] > g[:, 2])
    centre = (18, 32)
    assert img_near[centre][1] > img_far[centre][1]
    expect = np.rint(np.array(CLASS_COLOURS[CLASS_TREE]) * (1 - 0.7 * frame.perspective[centre] / 20.0))
    assert np.array_equal(img_near[centre], expect.astype(np.uint8))
    # nothing within range: sky above the horizon (bluer near the top), dark ground below
    top, above, below = img_near[0, 0].astype(int), img_near[17, 0].astype(int), img_near[35, 0].astype(int)
    assert frame.classes[0, 0] == CLASS_NONE and top[2] > top[0] and np.abs(above - SKY_HORIZON).max() < 20
    assert below.sum() < above.sum()
    with pytest.raises(ValueError, match="fog"):
        ColorCamera(fog=1.0)


def test_rgb_state_is_an_option_of_the_forest_env_with_the_same_rewards():
    from gymnasium.utils.env_checker import check_env

    from navlab.envs.aero import AeroForestEnv, AeroForestParams

    rgb, dep = AeroForestEnv(AeroForestParams(observation="rgb")), AeroForestEnv(AeroForestParams())
    check_env(rgb, skip_render_check=True)
    assert rgb.observation_space.shape == (3, 36, 64) and dep.observation_space.shape == (1, 36, 64)
    o, _ = rgb.reset(seed=4)
    dep.reset(seed=4)
    for a in (12, 3, 20, 12, 7):
        o, r, term, trunc, _ = rgb.step(a)
        od, rd, termd, truncd, _ = dep.step(a)
        assert r == rd and term == termd and np.array_equal(rgb.depth, dep.depth)
        if term or trunc:
            break
    assert np.array_equal(o.transpose(1, 2, 0), rgb.rgb_view())
    with pytest.raises(ValueError, match="observation"):
        AeroForestEnv(AeroForestParams(observation="infrared"))
