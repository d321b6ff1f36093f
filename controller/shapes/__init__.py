"""Shape functions (sections III to V): joint angles from a few shape parameters."""

from .base import Embedded, ShapeFunction, arc_length, in_plane
from .caterpillar import CaterpillarWave
from .hexapod import HexapodLegs, HexapodStance, sigmoid_leg_basis
from .numeric import NumericShape
from .serpenoid import LinearSerpenoid, Serpenoid
from .sidewinding import SidewindingWindows
from .twisted import TwistedWindows
from .windowed import WindowedSerpenoid
from .windows import WindowTrain

__all__ = ["CaterpillarWave", "Embedded", "HexapodLegs", "HexapodStance", "LinearSerpenoid", "NumericShape", "Serpenoid",
           "ShapeFunction", "SidewindingWindows", "TwistedWindows", "WindowTrain", "WindowedSerpenoid", "arc_length",
           "in_plane", "sigmoid_leg_basis"]
