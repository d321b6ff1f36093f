"""The CPG baselines of section VI (Ijspeert and Crespi 2007, modified)."""

from .controller import CPGController
from .lamprey import LampreyCPG, fit_serpenoid

__all__ = ["CPGController", "LampreyCPG", "fit_serpenoid"]
