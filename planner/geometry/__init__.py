"""Geometry of the floor and the vehicle body: obstacles, footprints, collision tests, Dubins
paths."""

from planner.geometry.collision import (
    CollisionReport,
    Footprint,
    check_trajectory,
    pose_collisions,
    pose_obstacles,
)
from planner.geometry.world import CircleObstacle, PolygonObstacle, World

__all__ = [
    "CircleObstacle",
    "CollisionReport",
    "Footprint",
    "PolygonObstacle",
    "World",
    "check_trajectory",
    "pose_collisions",
    "pose_obstacles",
]
