"""fig5: localized shape modulation with three windows (section IV-B, Fig. 5).

W = 3 static windows (omega = 0, psi = pi/6, eta = 1.5, mu = pi/3, pi, 5 pi/3), A_1..A_3
compliant through the DMP, eq. (10) (`three-windows`). Two hands press, 4 N each towards the
axis, on the crests of the head's and the middle window from t = 2 s to 5 s, then of the middle
and the back window from 6 s to 8 s (neighbouring crests lie on opposite sides: no net force).
Checks: each press lowers the windows it touches (by more than 5 %), the untouched window stays
within 10 % of 1, and all are back within 5 % of 1 at the end (t = 10 to 11 s).
"""

from __future__ import annotations

import numpy as np

from .pressing import Press, PressingExperiment, check, window

CONTROLLER = "three-windows"
CONSTANTS = {"omega": 0.0}
MU = (np.pi / 3, np.pi, 5 * np.pi / 3)
PRESSES = (Press((MU[0], MU[1]), (4.0, 4.0), 2.0, 5.0),
           Press((MU[1], MU[2]), (4.0, 4.0), 6.0, 8.0))
END = 11.0


def judge(s: dict) -> list[dict]:
    a = s["sigma_d"]
    checks = []
    for press, touched in zip(PRESSES, ((0, 1), (1, 2))):
        late = window(s, (press.start + press.end) / 2, press.end)
        during = window(s, press.start, press.end)
        for j in touched:
            mean = a[late, j].mean()
            checks.append(check(f"A_{j + 1} falls during the press at {press.start:g} to "
                                f"{press.end:g} s (second half, by more than 5 %)",
                                mean < 0.95, f"mean {mean:.3f}"))
        (free,) = set(range(3)) - set(touched)
        worst = np.abs(a[during, free] - 1.0).max()
        checks.append(check(f"A_{free + 1}, untouched, stays within 10 % of 1 from "
                            f"{press.start:g} to {press.end:g} s", worst <= 0.10,
                            f"largest deviation {100 * worst:.1f} %"))
    tail = np.abs(a[window(s, END - 1.0, END)] - 1.0).max()
    checks.append(check(f"all return within 5 % of 1 ({END - 1:g} to {END:g} s)", tail <= 0.05,
                        f"largest deviation {100 * tail:.2f} %"))
    return checks


EXPERIMENT = PressingExperiment("fig5", CONTROLLER, CONSTANTS, PRESSES, END, ("A1", "A2", "A3"),
                                "Fig. 5: three activation windows (eq. 10)", "A_j", judge)
trials, run, report = EXPERIMENT.trials, EXPERIMENT.run, EXPERIMENT.report
