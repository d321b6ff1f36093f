"""The robots the simulator can stand in for (docs/simulator.md)."""

from __future__ import annotations

from dataclasses import dataclass



@dataclass(frozen=True)
class RobotSpec:
    name: str
    n_modules: int
    module_mass: float  # kg
    module_length: float  # m
    module_diameter: float  # m
    spring_k: float  # N m / rad, the physical spring (firmware default register matches it)
    output_damping: float  # N m s / rad, viscous loss at the output
    peak_torque: float  # N m

    @property
    def nodes(self) -> range:
        """Node ids 1..N in body order."""
        return range(1, self.n_modules + 1)

    @property
    def body_length(self) -> float:
        """The chain's length, straight, m."""
        return self.n_modules * self.module_length

    @property
    def link_inertia(self) -> float:
        """One module's inertia about its joint axis at one end (slender rod, m L^2 / 3)."""
        return self.module_mass * self.module_length ** 2 / 3.0


# Module figures from the published SEA snake module spec sheet (docs/simulator.md):
# 5.08 cm diameter, 6.39 cm long, 0.205 kg, 7 N m peak. The spring stiffness is not published;
# 20 N m/rad keeps the 7 N m peak at 0.35 rad of deflection, inside the FEEDBACK field's range.
SNAKE18 = RobotSpec("snake18", 18, 0.205, 0.0639, 0.0508, 20.0, 0.05, 7.0)
HEXAPOD12 = RobotSpec("hexapod12", 12, 0.205, 0.0639, 0.0508, 20.0, 0.05, 7.0)
ROBOTS: dict[str, RobotSpec] = {r.name: r for r in (SNAKE18, HEXAPOD12)}


def robot(name: str) -> RobotSpec:
    try:
        return ROBOTS[name]
    except KeyError:
        raise ValueError(f"unknown robot {name!r}; known: {', '.join(ROBOTS)}") from None

