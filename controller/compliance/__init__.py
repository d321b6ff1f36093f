"""Compliance in joint space (eqs. 1, 2) and shape space (eqs. 9, 10)."""

from .admittance import ShapeAdmittance
from .dmp import ShapeDMP
from .dynamics import ShapeDynamics
from .force import ShapeForce
from .joint import JointAdmittance, pd_acceleration
from .limits import ParameterLimits
from .second_order import SecondOrder, resolve_gains

__all__ = ["JointAdmittance", "ParameterLimits", "SecondOrder", "ShapeAdmittance", "ShapeDMP",
           "ShapeDynamics", "ShapeForce", "pd_acceleration", "resolve_gains"]
