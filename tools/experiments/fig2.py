"""fig2: whole-body amplitude compliance (section IV-A, Fig. 2).

A static wave (omega = 0) of eq. (12) with the amplitude A1 compliant through shape-space
admittance, eq. (9) (`whole-body-admittance`). From t = 1 s to 3.5 s hands flatten the wave:
8 N on the middle crest towards the axis, 4 N on each of the two outer crests (no net force).
Checks: A_d falls during the press (by more than 5 %), and is back
within 5 % of A0 from 2 s after the release to the end (t = 8 s).
"""

from __future__ import annotations

import numpy as np

from .pressing import Press, PressingExperiment, check, window

CONTROLLER = "whole-body-admittance"
CONSTANTS = {"omega": 0.0, "compliant": ["A1"]}
PRESSES = (Press((np.pi / 3, np.pi, 5 * np.pi / 3), (4.0, 8.0, 4.0), 1.0, 3.5),)
END = 8.0


def judge(s: dict) -> list[dict]:
    i = s["names"].index("A1")
    a0 = float(s["sigma_0"][-1, i])
    a = s["sigma_d"][:, i]
    pressed = a[window(s, 2.25, 3.5)].mean()
    after = np.abs(a[window(s, 5.5, END)] - a0).max() / a0
    return [
        check("A_d falls during the press (second half, by more than 5 % of A0)",
              pressed < 0.95 * a0, f"A_d mean {pressed:.3f} vs A0 {a0:.3f} "
              f"({100 * (pressed / a0 - 1):+.1f} %)"),
        check("A_d is within 5 % of A0 from 2 s after the release (t = 5.5 s) to the end",
              after <= 0.05, f"largest deviation {100 * after:.2f} %"),
    ]


EXPERIMENT = PressingExperiment("fig2", CONTROLLER, CONSTANTS, PRESSES, END, ("A1",),
                                "Fig. 2: whole-body amplitude compliance (eq. 9)", "A_d, rad",
                                judge)
trials, run, report = EXPERIMENT.trials, EXPERIMENT.run, EXPERIMENT.report
