"""`sea log plot`'s pictures: a log's fields against time, read in one pass per topic, drawn
with matplotlib (the `[plot]` extra's, imported only here)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..logs.reader import checked_log, read_messages


def fields_series(path: str, topic: str, fields: list[str]
                  ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """(times, values) of each of `fields` of one topic, in one pass through the log; values
    (T,) or (T, K) for arrays."""
    ts, vs = [], {f: [] for f in fields}
    for tp, t, msg in read_messages(checked_log(path), {topic}):
        if tp == topic:
            for field in fields:
                if field not in msg:
                    raise ValueError(f"{topic} has no field {field!r}; fields: {', '.join(msg)}")
                vs[field].append(msg[field])
            ts.append(t)
    if not ts:
        raise ValueError(f"{path}: no messages on {topic}")
    times = np.array(ts)
    return {f: (times, np.array(v, dtype=float)) for f, v in vs.items()}


def _matplotlib():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_fields(path: str, fields: list[str], out: str | Path, names: dict | None = None) -> Path:
    specs = [spec.rpartition(".")[::2] for spec in fields]  # (topic, field)
    for spec, (topic, _) in zip(fields, specs):
        if not topic.startswith("/"):
            raise ValueError(f"--field {spec!r}: expected TOPIC.FIELD such as /shape.sigma_d")
    wanted: dict[str, list[str]] = {}  # topic -> its fields: one pass through the log each
    for topic, field in specs:
        wanted.setdefault(topic, []).append(field)
    data = {(topic, field): ts for topic, fs in wanted.items()
            for field, ts in fields_series(path, topic, fs).items()}
    plt = _matplotlib()
    fig, axes = plt.subplots(len(fields), 1, figsize=(9, 2.6 * len(fields)), sharex=True,
                             squeeze=False)
    for ax, spec, (topic, field) in zip(axes[:, 0], fields, specs):
        t, v = data[(topic, field)]
        labels = (names or {}).get(topic)
        if v.ndim == 1:
            ax.plot(t, v, lw=1)
        else:
            for i in range(v.shape[1]):
                ax.plot(t, v[:, i], lw=1, label=labels[i] if labels and i < len(labels) else str(i))
            if v.shape[1] <= 12:
                ax.legend(fontsize=7, ncol=min(v.shape[1], 6), loc="upper right")
        ax.set_ylabel(spec, fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return Path(out)


def plot_preset(path: str | Path, out: str | Path, preset: str = "shape") -> Path:
    """shape: sigma_d and F_sigma per shape parameter (the paper's Figs. 2 and 5)."""
    names = None
    for _, _, msg in read_messages(checked_log(str(path)), {"/shape"}):
        names = msg["names"]
        break
    if names is None:
        raise ValueError(f"{path}: no /shape messages to plot")
    return plot_fields(str(path), ["/shape.sigma_d", "/shape.force"], out, {"/shape": names})
