"""Where the body is pointing, on the host, from what comes over the bus: the snake's
kinematic chain from its joint angles (chain), the virtual chassis (chassis), which modules'
IMUs to trust (health), and the orientation filter that fuses every module's gyro and
accelerometer into the chassis's roll, pitch and yaw (estimator). docs/estimation.md."""

from .chain import CHAINS, SnakeChain, chain
from .chassis import body_heading, virtual_chassis
from .estimator import Chassis, ChassisEstimator
from .health import ImuHealth

__all__ = ["CHAINS", "Chassis", "body_heading", "ChassisEstimator", "ImuHealth", "SnakeChain", "chain",
           "virtual_chassis"]
