"""The caterpillar gait (controller.shapes.caterpillar, registry `caterpillar`): a vertical wave
run tail to head moves the 3-D snake head first on the isotropic floor, and the sway keeps it
standing (docs/controller.md)."""

from __future__ import annotations

import json

import numpy as np

from controller.registry import build
from controller.observation import Observation
from sim import worlds
from sim.world.robots import SNAKE18
from sim.module.signals import POSITION
from tools.cli import main


def test_the_registrys_caterpillar_is_held_by_default_and_may_yield():
    ctl = build("caterpillar")
    assert ctl.shape.names == ("A", "S")
    assert not ctl.dynamics.force_law.compliant.any()  # the training piles' choice
    ctl = build("caterpillar", {"compliant": ["A"], "stiffness": 5.0})
    assert list(ctl.dynamics.force_law.compliant) == [True, False]


def test_a_wave_run_tail_to_head_moves_it_head_first_and_the_reverse_tail_first(tmp_path,
                                                                                capsys):
    """A direct wave: the body goes the way the wave runs (the troughs stand, the humps are
    carried). The vertical wave alone (no sway; on the bare floor nothing tips it over), both
    ways, through the daemon on `flat`, 6 s, the same whole periods for both."""
    progress = {}
    for name, omega in (("forward", -4.8), ("reverse", 4.8)):
        controller = tmp_path / f"{name}.toml"
        controller.write_text(f'controller = "caterpillar"\nomega = {omega}\nsway = 0.0\n')
        assert main(["control", "--sim", "flat", "--controller", str(controller), "--duration", "6",
                     "--ramp", "1", "--log", str(tmp_path / f"{name}.mcap"), "--no-can-log",
                     "--json"]) == 0
        progress[name] = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["progress_m"]
    assert progress["forward"] > 0.2  # 0.38 m measured
    assert progress["reverse"] < -0.1  # -0.22 m measured


def _highest_hump(sway: float, world: str, seconds: float) -> np.ndarray:
    """The highest module centre every 0.5 s, the held caterpillar with this sway, in-process
    on the MuJoCo backend (the simulator's ground truth, for this test only)."""
    ctl = build("caterpillar", {"sway": sway})
    be = worlds.build(world, SNAKE18)
    n, dt = 18, 0.01
    theta, sent, tops = ctl.reset(0.0), np.zeros(n), []
    for k in range(int(seconds / dt)):
        target = min(1.0, k / 100) * theta
        sent = sent + np.clip(target - sent, -0.06, 0.06)  # the modules' 6 rad/s
        be.command(np.full(n, POSITION), sent, np.zeros(n), np.full(n, 6.0), np.full(n, 7.0))
        be.step(dt)
        s = be.sense()
        theta = ctl.step(Observation.of_torque(-20.0 * (s.motor_angle - s.output_angle)), dt)
        if k % 50 == 0:
            tops.append(be.module_positions()[:, 2].max())
    return np.array(tops)


def test_without_the_sway_the_rocks_tip_it_onto_its_side_and_with_it_it_stands():
    """Troughs in a line give no footing sideways: among rocks the humps fall over and the
    body lies on its side (every module centre at the capsule's radius, 2.5 cm). With the
    sway the troughs zigzag and the humps stay up (above 5 cm) the whole time."""
    bare = _highest_hump(0.0, "rocks:2101", 10.0)
    swayed = _highest_hump(0.39, "rocks:2101", 10.0)
    assert bare[-6:].max() < 0.035
    assert swayed[4:].min() > 0.05
