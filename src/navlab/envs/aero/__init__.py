"""The 2.5D aerial world shared by chapters 02 and 06: prisms, a depth camera, a LiDAR fan, an
ultrasonic range finder and its filter, a point-mass multirotor, and the chapter envs."""

from navlab.envs.aero.sensors import ColorCamera, DepthCamera, DepthFrame, DepthNoise, Lidar
from navlab.envs.aero.ultrasonic import HCSR04, UltrasonicFilter, avoid_distance, dodge_speed, speed_of_sound
from navlab.envs.aero.vehicle import Vehicle, VehicleParams
from navlab.envs.aero.world import (
    CLASS_GROUND, CLASS_MOVING, CLASS_NAMES, CLASS_NONE, CLASS_TREE, CLASS_WALL, ID_GROUND, ID_NONE,
    ForestSpec, Terrain, World, forest, load_map, poisson_disk, random_world,
)
from navlab.envs.aero.forest_flight import AeroForestEnv, AeroForestParams  # noqa: E402

__all__ = [
    "AeroForestEnv", "AeroForestParams", "CLASS_GROUND", "CLASS_MOVING", "CLASS_NAMES", "CLASS_NONE",
    "CLASS_TREE", "CLASS_WALL", "ColorCamera", "DepthCamera", "DepthFrame", "DepthNoise", "ForestSpec", "HCSR04",
    "ID_GROUND", "ID_NONE", "Lidar", "Terrain", "UltrasonicFilter", "Vehicle", "VehicleParams", "World",
    "avoid_distance", "dodge_speed", "forest", "load_map", "poisson_disk", "random_world", "speed_of_sound",
]
from navlab.envs.aero import ch06 as _ch06  # noqa: E402,F401  (ch06 helper: registers navlab/SaferSACNav-v0)
