"""Probe (issue 15): would a coarser MuJoCo solver setting earn its place on the rock pile?

    python bench/mujoco_solver_probe.py [--seconds 10] [--world rocks:1]   # or pegs3d:1100

The 3-D snake under the same open-loop serpenoid commands, physics only, with MuJoCo's
default solver settings and with coarser ones. For each setting:
- the time per control period;
- the mean absolute difference of the total contact normal force on the robot from the
  default run's, period by period (`mj_contactForce`, summed over the contacts);
- the vertical components of the contact forces, summed, against the robot's weight (the
  check that the contacts carry the body, whatever their softness);
- how far the centre of mass ends up from the default run's.

A setting worth having would be markedly faster with forces and path close to the default's.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from controller.registry import build
from controller.observation import Observation
from sim import worlds
from sim.world.robots import SNAKE18
from sim.module.signals import POSITION

N, DT = 18, 0.01
SETTINGS = {"tolerance 1e-6": {"tolerance": 1e-6}, "tolerance 1e-5": {"tolerance": 1e-5},
            "iterations 20": {"iterations": 20}, "ls_iterations 10": {"ls_iterations": 10},
            # the cone the 3-D worlds had until 2026-12-20: faster per contact, but anisotropic
            # in the world's frame (docs/simulator.md, "The 3-D floor's friction cone")
            "pyramidal cones": {"cone": mujoco.mjtCone.mjCONE_PYRAMIDAL},
            # harder contacts (issue 31: the free floor's drift reaches the Coulomb limit),
            # a world option: the physics step becomes 0.25 ms
            "contact time 0.5 ms": {"world_options": {"contact_time": 0.0005}}}


def run(settings: dict, seconds: float, world: str
        ) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """(total contact normal force each period, centre of mass each period, us per period,
    the contact forces' vertical components summed, each period)."""
    settings = dict(settings)
    be = worlds.build(world, SNAKE18, **settings.pop("world_options", {}))
    for name, value in settings.items():
        setattr(be.model.opt, name, value)
    ctl = build("serpenoid")
    theta, ones, contact = ctl.reset(), np.ones(N), np.zeros(6)
    forces, coms, wall, up = [], [], 0.0, []
    for k in range(int(round(seconds / DT))):
        be.command(np.full(N, POSITION), min(1.0, k / 200) * theta, 0 * ones, 6 * ones,
                   7 * ones)
        t0 = time.perf_counter()
        be.step(DT)
        wall += time.perf_counter() - t0
        theta = ctl.step(Observation.of_torque(np.zeros(N)), DT)
        total, vertical = 0.0, 0.0
        for i in range(be.data.ncon):
            mujoco.mj_contactForce(be.model, be.data, i, contact)
            total += contact[0]
            # the force in the world (the contact frame's rows are its axes), upwards
            vertical += abs(float(be.data.contact[i].frame.reshape(3, 3).T[2] @ contact[:3]))
        forces.append(total)
        up.append(vertical)
        coms.append(be.centre_of_mass())
    return np.array(forces), np.array(coms), wall / len(forces) * 1e6, np.array(up)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--world", default="rocks:1")
    args = ap.parse_args()
    weight = SNAKE18.n_modules * SNAKE18.module_mass * 9.81
    base_f, base_c, base_t, base_up = run({}, args.seconds, args.world)
    print(f"{args.world}, {args.seconds:g} s: default settings {base_t:.0f} us per period, mean "
          f"contact normal force {base_f.mean():.2f} N; vertical forces {base_up.mean():.2f} N "
          f"against the weight {weight:.2f} N")
    for name, settings in SETTINGS.items():
        f, c, t, up = run(settings, args.seconds, args.world)
        rel = np.abs(f - base_f).mean() / base_f.mean()
        apart = np.linalg.norm(c - base_c, axis=1)
        print(f"  {name}: {t:.0f} us per period (x{base_t / t:.2f}); contact force off by "
              f"{100 * rel:.1f} % of its mean; centre of mass up to {1000 * apart.max():.1f} mm "
              f"away, {1000 * apart[-1]:.1f} mm at the end; vertical forces {up.mean():.2f} N")


if __name__ == "__main__":
    main()
