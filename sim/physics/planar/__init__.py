"""The planar world (pymunk): the 18-module snake among pegs, behind the simulated modules."""

from .backend import PlanarBackend
from ...world.pegs import PEG_FRICTION, PegArray, free, lattice, random_board
from .push import Push
from .world import GROUND_FRICTION, PlanarWorld

__all__ = ["GROUND_FRICTION", "PEG_FRICTION", "PegArray", "PlanarBackend", "PlanarWorld", "Push",
           "free", "lattice", "random_board"]
