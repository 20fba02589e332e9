"""World, generators, maps and the vehicle of the 2.5D aerial world."""

import math

import numpy as np
import pytest

from navlab.envs.aero import (CLASS_MOVING, CLASS_TREE, CLASS_WALL, ForestSpec, Vehicle, VehicleParams, World,
                              forest, load_map, poisson_disk)
from navlab.paths import data_path


def test_poisson_disk_spacing_and_determinism():
    a = poisson_disk(np.random.default_rng(1), (0, 30, 0, 20), 3.0)
    b = poisson_disk(np.random.default_rng(1), (0, 30, 0, 20), 3.0)
    np.testing.assert_array_equal(a, b)
    d = np.hypot(*(a[:, None, :] - a[None, :, :]).transpose(2, 0, 1))
    assert d[~np.eye(len(a), dtype=bool)].min() >= 3.0
    assert len(a) > 30  # fills the area


def test_forest_seeded_classes_walls_and_clear_start():
    w1, w2 = forest(7), forest(7)
    np.testing.assert_array_equal(w1.cylinders, w2.cylinders)
    assert not np.array_equal(forest(8).cylinders, w1.cylinders)
    assert w1.n_boxes == 4 and set(w1.classes[w1.n_cylinders:]) == {CLASS_WALL}
    assert set(w1.classes[: w1.n_cylinders]) == {CLASS_TREE}
    assert np.all(np.hypot(w1.cylinders[:, 0], w1.cylinders[:, 1]) > ForestSpec().clear_radius)
    np.testing.assert_array_equal(w1.ids, np.arange(1, len(w1) + 1))


def test_moving_cylinders_bounce_inside_bounds():
    w = forest(3, ForestSpec(n_moving=5, moving_speed=3.0))
    moving = w.classes[: w.n_cylinders] == CLASS_MOVING
    assert moving.sum() == 5
    start = w.cylinders.copy()
    for _ in range(400):
        w.step(0.1)
    xmin, xmax, ymin, ymax = w.bounds
    c = w.cylinders
    assert np.all(c[:, 0] - c[:, 2] >= xmin - 1e-9) and np.all(c[:, 0] + c[:, 2] <= xmax + 1e-9)
    assert np.all(c[:, 1] - c[:, 2] >= ymin - 1e-9) and np.all(c[:, 1] + c[:, 2] <= ymax + 1e-9)
    np.testing.assert_array_equal(c[~moving], start[~moving])
    assert np.all(np.abs(c[moving, :2] - start[moving, :2]).sum(axis=1) > 0)


def test_surface_distance_cylinder_box_and_height():
    w = World(cylinders=[(5, 0, 1, 2)], boxes=[(0, 5, 2, 1, math.pi / 2, 4)])
    assert w.surface_distance(2, 0, 1) == (pytest.approx(2.0), 1)
    assert w.surface_distance(2, 0, 3)[1] != 1  # above the 2 m trunk
    d, i = w.surface_distance(0, 5 - 2 - 1.5, 1)  # the rotated box's half length lies along y
    assert i == 2 and d == pytest.approx(1.5)
    assert w.surface_distance(0, 5, 1)[0] < 0  # inside


def test_bad_world_input_is_named():
    with pytest.raises(ValueError, match="radius > 0"):
        World(cylinders=[(0, 0, -1, 2)])
    with pytest.raises(ValueError, match="rows of 4"):
        World(cylinders=[(0, 0, 1)])
    with pytest.raises(ValueError, match="one row per cylinder"):
        World(cylinders=[(0, 0, 1, 2)], velocities=[(1, 0), (0, 1)])


def test_ch02_maps_load():
    for name in ("ch02_one_tree", "ch02_two_trees"):
        w = load_map(str(data_path("maps", f"{name}.json")))
        assert w.n_cylinders in (1, 2) and w.n_boxes == 0


def test_vehicle_lag_and_ceiling():
    v = Vehicle(z=9.5, params=VehicleParams(tau=0.3, z_max=10.0))
    v.step((2.0, 1.0, 0.0), 3.0)
    assert v.v == pytest.approx(2.0, rel=1e-3) and v.z == 10.0
    v2 = Vehicle()
    v2.step((2.0, 0.0, 0.0), 0.3)
    assert v2.v == pytest.approx(2.0 * (1 - math.exp(-1)), rel=1e-6)  # first-order lag after one tau


def test_vehicle_cannot_tunnel_through_a_thin_wall():
    wall = World(boxes=[(5.0, 0.0, 0.02, 5.0, 0.0, 10.0)])  # 4 cm thick
    v = Vehicle(x=0.0, y=0.0, z=3.0, v=5.0, params=VehicleParams(max_speed=5.0))
    report = v.step((5.0, 0.0, 0.0), 2.0, wall)  # 10 m in one step
    assert report.collided and report.hit_id == 1 and v.x < 5.0
    assert report.substeps > 1


def test_vehicle_hits_the_ground_and_moving_obstacles():
    v = Vehicle(z=1.0)
    assert v.step((1.0, -2.0, 0.0), 2.0, World()).hit_id == 0
    w = World(cylinders=[(3.0, 0.0, 0.5, 5.0)], velocities=[(-4.0, 0.0)], bounds=(-20, 20, -20, 20))
    v = Vehicle(z=2.0, v=0.0)
    assert v.step((0.0, 0.0, 0.0), 1.0, w, move_world=True).collided
