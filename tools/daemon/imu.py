"""A session's IMUs (protocol v1.1): which modules carry one (read from their registers), the
schedule their frames are asked for at (`imu_divider`), and the estimator the loop runs on them.
A v1.0 module, or one without the part, runs all the same: the report names it."""

from __future__ import annotations

from dataclasses import dataclass, field

from controller.estimation import CHAINS, ChassisEstimator

import numpy as np

# the kinematic chain of each robot, by the engine of its simulated world (the planar world's
# yaw joints sit elsewhere along the body than the 3-D one's: controller.estimation.chain);
# on hardware, the 3-D body's
CHAIN_OF = {("snake18", "planar"): "snake18-planar", ("snake18", "mujoco"): "snake18",
            ("snake18", None): "snake18"}


@dataclass
class ImuReport:
    """What the session found and asked for, for its summary and log."""

    divider: int
    with_imu: list[int] = field(default_factory=list)
    lacking: dict[int, str] = field(default_factory=dict)  # node -> why (protocol v1.0, ...)
    chain: str | None = None

    def text(self) -> str:
        if not self.divider:
            return "IMU frames off (--imu-divider 0)"
        said = f"IMU frames every {self.divider} SYNC(s) from {len(self.with_imu)} module(s)"
        if self.lacking:
            said += "; without an IMU: " + ", ".join(f"node {n} ({why})"
                                                     for n, why in self.lacking.items())
        said += (f"; the estimate on the {self.chain} chain" if self.chain else
                 "; no estimate of the body's heading (no chain for this robot, or no IMU)")
        return said

    def as_dict(self) -> dict:
        return {"divider": self.divider, "modules": self.with_imu,
                "lacking": {str(n): why for n, why in self.lacking.items()},
                "chain": self.chain}


def configure_imu(group, divider: int, robot: str, engine: str | None,
                  chain: str | None = None) -> tuple[ChassisEstimator | None, ImuReport]:
    """Ask every module that has an IMU for its frames every `divider` SYNCs (0: none), and
    make the estimator for the robot's chain (`chain`, or the one CHAIN_OF gives)."""
    report = ImuReport(int(divider))
    if not divider:
        return None, report
    caps = group.capabilities()
    report.with_imu = [n for n, c in caps.items() if c.imu]
    report.lacking = {n: c.lacks() for n, c in caps.items() if not c.imu}
    if report.with_imu:
        group.configure({"imu_divider": int(divider)}, report.with_imu)
    name = chain or CHAIN_OF.get((robot, engine))
    if name is None or not report.with_imu:
        return None, report
    if name not in CHAINS:
        raise ValueError(f"--chain {name!r}: one of {', '.join(CHAINS)}")
    present = np.array([n in report.with_imu for n in group.nodes])
    report.chain = name
    return ChassisEstimator(CHAINS[name], present=present), report
