"""The 3-D worlds of sections IV-C and V in MuJoCo: the snake on rocks (hexapod to come)."""

from .backend import MujocoBackend
from .mjcf import World3D, snake_mjcf
from .worlds import parse_world_3d

__all__ = ["MujocoBackend", "World3D", "parse_world_3d", "snake_mjcf"]
