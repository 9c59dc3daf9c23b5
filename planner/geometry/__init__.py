"""Geometry of the floor and the vehicle body: obstacles, speed zones, footprints, collision
tests, Dubins paths."""

from planner.geometry.collision import (
    CollisionReport,
    Footprint,
    check_trajectory,
    pose_collisions,
    pose_obstacles,
)
from planner.geometry.world import CircleObstacle, PolygonObstacle, World
from planner.geometry.zones import SpeedZone, ZoneMap

__all__ = [
    "CircleObstacle",
    "CollisionReport",
    "Footprint",
    "PolygonObstacle",
    "SpeedZone",
    "World",
    "ZoneMap",
    "check_trajectory",
    "pose_collisions",
    "pose_obstacles",
]
