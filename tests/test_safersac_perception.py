"""Perception against the 2.5D world's ground truth: Eq. 4, grouping, IQR+MAD, Kalman, U-depth."""

import math

import numpy as np
import pytest

from navlab.agents.safersac.perception import (CameraIntrinsics, ObstacleTracker, detect_semantic, detect_udepth,
                                               iqr_mad_filter, points_eq4, points_pinhole)
from navlab.envs.aero.sensors import DepthCamera, DepthNoise
from navlab.envs.aero.world import World, ForestSpec, forest

W, H, FOV, RANGE = 64, 36, 90.0, 30.0
K = CameraIntrinsics.from_fov(W, H, FOV, RANGE)


def cam(noise=False):
    return DepthCamera(W, H, FOV, RANGE, noise=DepthNoise() if noise else None)


def three_trees(**kw):
    return World([(10, 1, 1.0, 15), (20, -1, 1.5, 15), (15, 6, 0.8, 15)], bounds=(-50, 50, -50, 50), **kw)


def test_eq4_equals_pinhole_unprojection_and_the_true_hit_points():
    w = forest(2, ForestSpec(size=60, spacing=6, walls=False))
    c = cam()
    pos, yaw = np.array([3.0, -2.0, 5.0]), 0.7
    f = c.render_frame(w, pos, yaw)
    valid = f.perspective < RANGE - 1e-6
    assert valid.mean() > 0.5
    p4, pp = points_eq4(f.planar, f.perspective, K), points_pinhole(f.planar, K)
    assert np.allclose(p4[valid], pp[valid], atol=1e-6)
    # the points lie on the surfaces the camera hit: tree pixels at the trunk radius, ground pixels at z = 0
    world = np.array([ObstacleTracker.to_world(p, pos, yaw) for p in p4[valid]])
    ids = f.instance[valid]
    tree = ids > 0
    cyl = w.cylinders[ids[tree] - 1]
    r = np.hypot(world[tree, 0] - cyl[:, 0], world[tree, 1] - cyl[:, 1])
    assert np.allclose(r, cyl[:, 2], atol=1e-6)
    assert np.allclose(world[ids == 0, 2], 0.0, atol=1e-6)
    # a plausible wrong unprojection (left/right swapped) does not match the surfaces
    wrong = np.array([ObstacleTracker.to_world(p * [1, -1, 1], pos, yaw) for p in p4[valid]])
    r_wrong = np.hypot(wrong[tree, 0] - cyl[:, 0], wrong[tree, 1] - cyl[:, 1])
    assert not np.allclose(r_wrong, cyl[:, 2], atol=1e-2)


def test_semantic_detection_finds_each_tree():
    w = three_trees()
    pos = np.array([0.0, 0.0, 5.0])
    f = cam().render_frame(w, pos, 0.0)
    dets = detect_semantic(f.planar, f.perspective, f.instance, K)
    assert sorted(d.label for d in dets) == [1, 2, 3]
    for d in dets:
        x, y, r, _ = w.cylinders[d.label - 1]
        true_dist = math.hypot(x, y) - r
        assert d.distance == pytest.approx(true_dist, abs=0.15)
        wc = ObstacleTracker.to_world(d.centre, pos, 0.0)
        assert math.hypot(wc[0] - x, wc[1] - y) < r + 0.3  # box centre inside the trunk's footprint (+pixel)
        # robust width: IQR+MAD may drop an edge column of a curved trunk at this resolution
        assert 0.5 * 2 * r < d.size[0] < 1.2 * 2 * r
    for d in detect_semantic(f.planar, f.perspective, f.instance, K, robust=False):
        r = w.cylinders[d.label - 1][2]
        assert d.size[0] <= 2 * r + 0.3  # never wider than the trunk (tree 2 is partly hidden by tree 1)
        if d.label == 1:  # the nearest, unoccluded trunk: raw width ≈ diameter minus about one pixel
            assert d.size[0] == pytest.approx(2 * r, rel=0.35)
    assert dets[0].distance <= dets[1].distance <= dets[2].distance


def test_occluded_object_parts_are_merged_by_id():
    # a thin near pole splits the far wall-like trunk in two
    w = World([(6, 0, 0.3, 15), (20, 0, 4.0, 15)], bounds=(-50, 50, -50, 50))
    f = cam().render_frame(w, (0, 0, 5), 0.0)
    far = [d for d in detect_semantic(f.planar, f.perspective, f.instance, K) if d.label == 2]
    assert len(far) == 1 and far[0].n_parts == 2
    split = [d for d in detect_semantic(f.planar, f.perspective, f.instance, K, merge_same_id=False) if d.label == 2]
    assert len(split) == 2


def test_iqr_mad_removes_flying_pixels():
    rng = np.random.default_rng(0)
    d = np.concatenate([10 + 0.05 * rng.standard_normal(200), rng.uniform(10, 25, 20)])
    keep = iqr_mad_filter(d)
    assert keep[:200].mean() > 0.97 and keep[200:].mean() < 0.3
    # against ground truth on noisy frames: the filtered box is closer to the noise-free box than raw min/max
    w = forest(1, ForestSpec(size=80, spacing=8, radius_range=(0.5, 2.0), walls=False))
    c, cn = cam(), cam(noise=True)
    err = {True: [], False: []}
    for k in range(8):
        pos, yaw = (rng.uniform(-20, 20), rng.uniform(-20, 20), 5.0), rng.uniform(-3, 3)
        gt = {d.label: d.box for d in detect_semantic(*cam().render(w, pos, yaw), K, robust=False)}
        fr = cn.render_frame(w, pos, yaw, rng=np.random.default_rng(k))
        for robust in (True, False):
            for det in detect_semantic(fr.planar, fr.perspective, fr.instance, K, robust=robust):
                if det.label in gt:
                    err[robust].append(np.abs(det.box - gt[det.label]).mean())
    assert np.mean(err[True]) < 0.6 * np.mean(err[False])


def test_kalman_tells_static_from_dynamic_with_speed():
    w = World([(15, 4, 1.0, 15), (18, -8, 0.6, 15), (12, -2, 1.2, 15)],
              velocities=[(0, 0), (0, 2.0), (-1.0, 0.0)], bounds=(-50, 50, -50, 50))
    c = cam(noise=True)
    tr = ObstacleTracker(dt=0.5)
    rng = np.random.default_rng(0)
    pos, yaw = np.array([0.0, 0.0, 5.0]), 0.0
    for _ in range(8):
        f = c.render_frame(w, pos, yaw, rng=rng)
        tr.update(detect_semantic(f.planar, f.perspective, f.instance, K), pos, yaw)
        w.step(0.5)
        pos = pos + np.array([1.0, 0.0, 0.0])
    assert not tr.tracks[1].dynamic(tr.v_dynamic, tr.min_updates)
    assert tr.tracks[2].dynamic(tr.v_dynamic, tr.min_updates)
    assert np.linalg.norm(tr.tracks[2].kf.velocity) == pytest.approx(2.0, abs=0.5)  # 2 m/s, noisy depth, 8 frames
    assert np.linalg.norm(tr.tracks[1].kf.velocity) < 0.3


def test_tracker_without_ids_associates_by_position():
    tr = ObstacleTracker(dt=0.5)
    from navlab.agents.safersac.perception import Detection

    def det(x, y):
        return Detection(-1, np.array([x, y, 0.0]), np.ones(3), x, 10, np.zeros(6))
    for t in range(6):  # camera at the origin looking along +x: camera y is to the right (world -y)
        seen = tr.update([det(10.0, 0.0), det(12.0, 3.0 + 1.0 * t * 0.5)], np.zeros(3), 0.0)
    assert len(tr.tracks) == 2
    speeds = sorted(np.linalg.norm(t.kf.velocity) for t in tr.tracks.values())
    assert speeds[0] < 0.1 and speeds[1] == pytest.approx(1.0, abs=0.15)


def test_udepth_detector_finds_obstacles_without_labels():
    w = three_trees()
    f = cam().render_frame(w, (0, 0, 5), 0.0)
    ud = detect_udepth(f.planar, f.perspective, K, camera_height=5.0)
    sem = detect_semantic(f.planar, f.perspective, f.instance, K)
    assert len(ud) == len(sem) == 3
    assert [d.distance for d in ud] == pytest.approx([d.distance for d in sem], abs=0.3)
    assert all(d.label == -1 for d in ud)
    # ground alone gives no obstacle
    empty = World([], bounds=(-50, 50, -50, 50))
    g = cam().render_frame(empty, (0, 0, 5), 0.0)
    assert detect_udepth(g.planar, g.perspective, K, camera_height=5.0) == []


def test_shape_errors_are_named():
    with pytest.raises(ValueError, match="must all be"):
        detect_semantic(np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3), int), K)
