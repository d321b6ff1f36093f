"""The sidewinding gait (controller.shapes.sidewinding, registry `sidewinding`): on the 3-D
snake's isotropic floor it travels where the planar serpenoid does not, through the daemon."""

from __future__ import annotations

import json

import numpy as np
import pytest

from controller.registry import build
from tools.cli import main


def test_the_registrys_sidewinding_is_held_by_default_and_its_amplitudes_can_yield():
    ctl = build("sidewinding")
    names = ctl.shape.names
    assert names == tuple(f"A{k}" for k in range(1, 7)) + tuple(f"B{k}" for k in range(1, 7))
    assert not ctl.dynamics.force_law.compliant.any()  # the training piles' choice
    amplitudes = [n for n in names if n.startswith("A")]
    ctl = build("sidewinding", {"compliant": amplitudes, "stiffness": 5.0})
    assert list(ctl.dynamics.force_law.compliant) == [n.startswith("A") for n in names]
    with pytest.raises(ValueError, match="lift"):
        build("sidewinding", {"lift": "high"})


def test_on_the_flat_floor_it_travels_where_the_planar_serpenoid_does_not(tmp_path, capsys):
    """Isotropic Coulomb friction: an undulation in one plane gives almost no net motion
    (docs/simulator.md); lifting the sliding parts does (docs/controller.md, sidewinding).
    Both at the same omega, so the same whole periods are measured."""
    serpenoid = tmp_path / "serpenoid.toml"
    serpenoid.write_text('controller = "serpenoid"\nomega = 3.0\n')
    travelled = {}
    for name, controller in (("sidewinding", "sidewinding"), ("serpenoid", str(serpenoid))):
        assert main(["control", "--sim", "flat", "--controller", controller, "--duration", "5",
                     "--ramp", "1", "--log", str(tmp_path / f"{name}.mcap"), "--no-can-log",
                     "--json"]) == 0
        travelled[name] = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert travelled["sidewinding"]["distance_m"] > 0.5
    assert travelled["serpenoid"]["distance_m"] < 0.1
