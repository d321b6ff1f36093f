"""Benchmark of one control step of the controller library (issue 3).

    python bench/controller_step.py [--steps 5000] [--json]

One step is what the daemon calls each cycle: J^T tau_ext, the DMP step (eq. 10), window
recirculation (eq. 16), the shape update and Jacobian (eqs. 13 to 15 / 19) and theta_d.
Measured for the 18-module snake with nine windows (and the other snake controllers, for
reference) and for the hexapod, p50 and p99 of `perf_counter_ns` around `step()`.

Baseline, same run: the same nine-window and hexapod steps written as plain Python loops over
joints and windows (math module, lists), fed the same torques; the script checks that they
return the same setpoints as the library before it reports either figure.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time

import numpy as np

from controller.observation import Observation
from controller.registry import build


def timed(step, taus, dt: float) -> tuple[dict, list]:
    out, ns = [], []
    for tau in taus:
        t0 = time.perf_counter_ns()
        theta = step(tau, dt)
        ns.append(time.perf_counter_ns() - t0)
        out.append(theta)
    ns = np.array(ns[len(ns) // 10:]) / 1e3  # drop the warm-up tenth
    return {"us_p50": float(np.percentile(ns, 50)), "us_p99": float(np.percentile(ns, 99))}, out


class PlainNineWindows:
    """The nine-window step in plain Python, from the library controller's constants."""

    def __init__(self, ctl):
        shape, dmp = ctl.shape.inner, ctl.dynamics
        w = shape.windows
        self.idx = list(ctl.shape.indices)
        self.n_mod = ctl.n_joints
        self.s, self.eta, self.omega = list(shape.s), shape.eta, shape.omega
        self.offsets, self.spacing, self.speed = list(w.offsets), w.spacing, w.speed
        self.psi2, self.scale = 0.5 / w.psi ** 2, w.scale
        self.front, self.nw, self.nominal = w.n_front, w.n_windows, float(w.nominal_values[0])
        self.lattice = [self.nominal] * w.n_lattice
        self.phi = [list(map(float, x)) for x in dmp.ode.coefficients(0.01)]
        self.offset = list(dmp.force_law.offset)
        self.e, self.v = [0.0] * self.nw, [0.0] * self.nw
        self.t, self.epoch = 0.0, 0
        self.env, self.carrier = self._shape(self.t)

    def _shape(self, t):
        ph = math.fmod(self.speed * t, self.spacing)
        env = [[math.exp(-((s - (c + ph)) ** 2) * self.psi2) / self.scale for s in self.s]
               for c in self.offsets]
        return env, [math.sin(self.eta * s - self.omega * t) for s in self.s]

    def step(self, tau, dt):
        tau_in = [tau[i] for i in self.idx]
        p00, p01, g0, p10, p11, g1 = self.phi
        for j in range(self.nw):
            row = self.env[self.front + j]
            proj = sum(row[i] * self.carrier[i] * tau_in[i] for i in range(len(tau_in)))
            f = proj - self.offset[j]
            e, v = self.e[j], self.v[j]
            self.e[j] = p00[j] * e + p01[j] * v + g0[j] * f
            self.v[j] = p10[j] * e + p11[j] * v + g1[j] * f
        self.t += dt
        sigma = [self.nominal + e for e in self.e]
        n = math.floor(self.speed * self.t / self.spacing) - self.epoch
        if n:  # eq. (16), forward travel
            full = self.lattice[:]
            full[self.front:self.front + self.nw] = sigma
            self.lattice = [self.nominal] * n + full[:-n]
            self.e = [0.0] * n + self.e[:-n]
            self.v = [0.0] * n + self.v[:-n]
            self.epoch += n
            sigma = [self.nominal + e for e in self.e]
        self.env, self.carrier = self._shape(self.t)
        values = self.lattice[:]
        values[self.front:self.front + self.nw] = sigma
        theta = [0.0] * self.n_mod
        for i, joint in enumerate(self.idx):
            amp = sum(values[k] * self.env[k][i] for k in range(len(values)))
            theta[joint] = amp * self.carrier[i]
        return theta


class PlainHexapod:
    """The hexapod's anti-compliant step in plain Python."""

    def __init__(self, ctl):
        dmp = ctl.dynamics
        self.beta = [float(ctl.shape.basis[0, 0]), float(ctl.shape.basis[1, 0])]
        self.sigma0 = [float(x) for x in ctl.sigma_0]
        self.phi = [list(map(float, x)) for x in dmp.ode.coefficients(0.01)]
        self.gravity, self.sign = list(dmp.force_law.gravity), dmp.force_law.sign
        self.e, self.v = [0.0] * 6, [0.0] * 6

    def step(self, tau, dt):
        p00, p01, g0, p10, p11, g1 = self.phi
        theta = [0.0] * 12
        for leg in range(6):
            proj = self.beta[0] * tau[2 * leg] + self.beta[1] * tau[2 * leg + 1]
            f = self.sign * (proj - self.gravity[leg])
            e, v = self.e[leg], self.v[leg]
            self.e[leg] = p00[leg] * e + p01[leg] * v + g0[leg] * f
            self.v[leg] = p10[leg] * e + p11[leg] * v + g1[leg] * f
            a = self.sigma0[leg] + self.e[leg]
            theta[2 * leg], theta[2 * leg + 1] = self.beta[0] * a, self.beta[1] * a
        return theta


def measure(steps: int) -> dict:
    rng = np.random.default_rng(0)
    dt = 0.01
    result: dict = {"library": {}, "plain_python": {}}
    for name in ("nine-windows", "hexapod-anti-compliant", "three-windows", "six-windows",
                 "single-amplitude", "cpg-force", "torsional-windows", "whole-body-admittance"):
        ctl = build(name, {"friction_offset": 0.01} if "windows" in name and "torsional" not in name
                    else None)
        ctl.reset()
        taus = list(rng.normal(0, 0.3, (steps, ctl.n_joints)))
        observed = [Observation.of_torque(tau) for tau in taus]  # the loop hands these
        result["library"][name], out = timed(ctl.step, observed, dt)
        plain = {"nine-windows": PlainNineWindows, "hexapod-anti-compliant": PlainHexapod}.get(name)
        if plain is None:
            continue
        ctl.reset()
        ref = plain(ctl)
        lists = [list(map(float, tau)) for tau in taus]
        result["plain_python"][name], ref_out = timed(ref.step, lists, dt)
        worst = float(np.abs(np.array(out) - np.array(ref_out)).max())
        if worst > 1e-9:
            raise SystemExit(f"{name}: the plain-Python reference differs by {worst} rad")
        result["plain_python"][name]["max_difference_rad"] = worst
        result["plain_python"][name]["library_speedup_p50"] = (
            result["plain_python"][name]["us_p50"] / result["library"][name]["us_p50"])
    return result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    result = {"machine": f"{platform.python_implementation()} {platform.python_version()}, "
                         f"{platform.machine()}, numpy {np.__version__}",
              "target_us_p50": 60.0, **measure(args.steps)}
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(f"one control step, {args.steps} steps at dt = 10 ms ({result['machine']})")
    for name, lib in result["library"].items():
        line = f"  {name:24s} library p50 {lib['us_p50']:6.1f} us, p99 {lib['us_p99']:6.1f} us"
        ref = result["plain_python"].get(name)
        if ref:
            line += (f" | plain Python p50 {ref['us_p50']:6.1f} us, p99 {ref['us_p99']:6.1f} us"
                     f" (library x{ref['library_speedup_p50']:.1f})")
        print(line)
    print(f"target: p50 <= {result['target_us_p50']:.0f} us for nine-windows and the hexapod")


if __name__ == "__main__":
    main()
