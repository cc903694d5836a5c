"""The robot's world: floor plans in metres, their loaders, the bundled scenes, the robot and its sensors."""

from piprl.world.depth import DepthSensor, DepthSensorConfig
from piprl.world.floorplan import ROBOT_RADIUS_M, CellClass, FloorPlan, classify_obstacles
from piprl.world.io import (
    MapFormatError,
    load_floorplan,
    load_gibson_grid,
    load_ros_map,
    load_wall_json,
    save_ros_map,
)
from piprl.world.maps import BUNDLED_MAPS, MapEntry, is_bundled, load_bundled, load_scene, map_entry, parse_map_range
from piprl.world.robot import Action, Pose, Robot, RobotConfig, StepResult, wrap_deg

__all__ = [
    "BUNDLED_MAPS", "ROBOT_RADIUS_M", "Action", "CellClass", "DepthSensor", "DepthSensorConfig", "FloorPlan",
    "MapEntry", "MapFormatError", "Pose", "Robot", "RobotConfig", "StepResult", "classify_obstacles", "is_bundled",
    "load_bundled", "load_floorplan", "load_gibson_grid", "load_ros_map", "load_scene", "load_wall_json", "map_entry",
    "parse_map_range", "save_ros_map", "wrap_deg",
]
