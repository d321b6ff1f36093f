"""Shape-based compliant control (Travers et al., sections III to VI), in plain numpy.

- `controller.shapes`: shape functions h(sigma, t) and their Jacobians (eqs. 11 to 19).
- `controller.compliance`: joint admittance (eqs. 1, 2), shape admittance (eq. 9), the
  shape-space DMP (eq. 10) and the shape force with friction offset, gravity feed-forward and
  anti-compliance.
- `controller.cpg`: the CPG baselines of section VI.
- `controller.registry`: the compared controllers by name, from TOML constants.
- `ShapeController` / `CPGController`: one `step(obs, dt) -> theta_d` for the control loop, on
  an `Observation` (controller.observation); both read its joint torques alone (torque-only).
- `controller.estimation`: where the body points, from the modules' IMUs and joint angles.
"""

from .cpg import CPGController
from .interface import Controller
from .observation import Observation
from .shape_controller import ShapeController

__all__ = ["CPGController", "Controller", "Observation", "ShapeController"]
