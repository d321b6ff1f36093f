"""The registry's traversal gaits (issue 30): `obstacle-aided` for the peg boards, and
`caterpillar` and `sidewinding` for the 3-D snake's floor and rock piles (docs/controller.md). controller.registry
imports this module after its own entries, so these are listed after the paper's."""

from __future__ import annotations

import math

from .registry_parts import DMP, FRICTION, WAVE, WINDOWS, Key, dmp_of, in_plane_joints, register
from .shape_controller import ShapeController
from .shapes import CaterpillarWave, SidewindingWindows, WindowedSerpenoid, in_plane


OBSTACLE = {
    "n_windows": Key(6, "count", "W, travelling windows tiling the body (eqs. 13-16)"),
    "ahead": Key(0.0, "numbers", "g_ahead: gain on squeezing shape forces from ahead of the "
                                 "windows' crests (0 holds against them)"),
    "behind": Key(1.0, "numbers", "g_behind: gain on squeezing shape forces from behind them"),
    "outward": Key(1.0, "numbers", "g_out: gain on shape forces that widen the windows' bends"),
    "memory": Key(1.0, "number", "the stall detector's memory T_m, in wave periods"),
    "stuck_below": Key(0.1, "number", "q under which the torques repeat: stalled (z -> 1)"),
    "moving_above": Key(0.3, "number", "q over which they no longer repeat: moving (z -> 0)"),
    "turn": Key(0.4, "number", "kappa_max, rad: the unjamming turn's size"),
    "turn_rate": Key(0.2, "number", "r_turn, rad/s: how fast the turn builds while stalled"),
    "relax": Key(3.0, "number", "T_back, s: how fast the turn fades once moving"),
}


@register("obstacle-aided", "snake18",
           "travelling windows with directional compliance and a proprioceptive unjamming "
           "turn (controller.obstacle; docs/controller.md)",
           {**WAVE, "eta": Key(1.0, "number", "spatial frequency: waves along the body "
                                              "(eq. 11); 1.0 chosen on training boards")},
           WINDOWS, DMP, FRICTION, OBSTACLE)
def _obstacle(v):
    from .compliance.directional import DirectionalForce
    from .obstacle import ObstacleAided
    from .unjam import Unjam
    if v["omega"] == 0:
        raise ValueError("omega: the stall detector compares one wave period with the next; "
                         "it needs omega != 0")
    n = in_plane_joints(v)
    shape = WindowedSerpenoid(n, v["eta"], v["omega"], v["n_windows"], v["psi"],
                              amplitude=v["amplitude"], first_centre=v["first_centre"],
                              normalise=v["normalise"])
    dmp = dmp_of(v, shape, list(shape.names), friction_offset=v["friction_offset"])
    try:
        dmp.force_law = DirectionalForce(shape.n_params, shape.sigma0, ahead=v["ahead"],
                                         behind=v["behind"], outward=v["outward"],
                                         compliant=dmp.compliant,
                                         offset=v["friction_offset"])
        unjam = Unjam(v["modules"], 2 * math.pi / abs(v["omega"]), memory=v["memory"],
                      stuck_below=v["stuck_below"], moving_above=v["moving_above"],
                      turn=v["turn"], turn_rate=v["turn_rate"], relax=v["relax"])
    except ValueError as exc:
        raise ValueError(f"obstacle-aided: {exc}") from None
    return ObstacleAided(in_plane(shape, v["modules"]), dmp, unjam)


SIDEWINDING = {
    "n_windows": Key(6, "count", "W, travelling windows tiling the body (eqs. 13-16)"),
    "lift": Key(0.45, "number", "B0, rad: the out-of-plane wave's nominal amplitude (chosen "
                                "on training piles)"),
    "delta": Key(-math.pi / 2, "number", "the out-of-plane wave's phase against the in-plane "
                                         "one, rad (-pi/2 or pi/2: which way across the body)"),
}


@register("sidewinding", "snake18",
           "travelling windows in both planes, the vertical wave a quarter period behind "
           "(controller.shapes.sidewinding); held by default, the A_k may be made compliant "
           "(eq. 10)",
           {**WAVE, "eta": Key(1.0, "number", "spatial frequency: waves along the body (eq. 11); "
                                              "1.0 chosen on training piles"),
            "omega": Key(3.0, "number", "temporal frequency, rad/s (eq. 11); 3.0 chosen on "
                                        "training piles")},
           WINDOWS, DMP, FRICTION, SIDEWINDING)
def _sidewinding(v):
    shape = SidewindingWindows(v["modules"], v["eta"], v["omega"], v["n_windows"], v["psi"],
                               amplitude=v["amplitude"], lift=v["lift"], delta=v["delta"],
                               first_centre=v["first_centre"], normalise=v["normalise"])
    return ShapeController(shape, dmp_of(v, shape, [], friction_offset=v["friction_offset"]))


CATERPILLAR = {
    "eta": Key(2.4, "number", "the vertical wave's spatial frequency: waves along the body"),
    "omega": Key(-4.8, "number", "its temporal frequency, rad/s; negative runs it tail to head, "
                                 "which moves the body head first"),
    "amplitude": Key(0.74, "number", "A0, rad: the vertical wave's nominal amplitude"),
    "sway": Key(0.39, "number", "S0, rad: the lateral sway's, at half the wave's frequency"),
    "phase": Key(5.63, "number", "the sway's phase against the wave, rad"),
    "modules": WAVE["modules"],
}


@register("caterpillar", "snake18",
           "a vertical wave run tail to head over a lateral sway at half its frequency "
           "(controller.shapes.caterpillar); held by default, A or S may be made compliant "
           "(eq. 10)",
           CATERPILLAR, DMP)
def _caterpillar(v):
    shape = CaterpillarWave(v["modules"], v["eta"], v["omega"], amplitude=v["amplitude"],
                            sway=v["sway"], phase=v["phase"])
    return ShapeController(shape, dmp_of(v, shape, []))
