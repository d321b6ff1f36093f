"""The paper's experiments, reproduced through the whole stack (`sea experiment NAME`).

Each experiment is a module with `trials(opts) -> [Trial]`, `run(trial) -> dict` (in a
worker process) and `report(trials, results, opts) -> dict` (tables, figures, checks):
- fig2: whole-body amplitude compliance under a press (section IV-A);
- fig5: three activation windows pressed in turn (section IV-B);
- fig10: the six controllers on randomized peg arrays (section VI);
- calibrate: the friction offset F_offset that fig10 uses (section VI's procedure);
- fig6, fig7: torsional compliance on a rock and over rock piles (section IV-C, MuJoCo);
- fig9: the hexapod levelling itself on a rising platform (section V, MuJoCo);
- goal: a planner steering the snake to a goal through the daemon's command channel;
- adapt: a nominal shape that adapts against the same controller without it (fig10's boards);
- imu: the host's estimate of where the body points against the simulator's truth, in every
  world family (docs/estimation.md).
"""

EXPERIMENTS = ("fig2", "fig5", "fig10", "calibrate", "fig6", "fig7", "fig9", "goal", "adapt",
               "imu")
