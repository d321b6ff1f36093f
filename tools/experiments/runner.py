"""Trials as independent tasks on a local process pool, with a progress bar.

A `Trial` is plain data (the experiment's name, a key, JSON-able parameters, an output
folder). `run_trials` hands each to `run_one` in a worker process, which imports the
experiment and runs it: nothing but the trial crosses the process boundary, so a distributed
backend can take the same trials unchanged.
"""

from __future__ import annotations

import importlib
import multiprocessing
import sys
import threading
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from typing import Any

from tqdm import tqdm

from tools.daemon import progress as run_progress


@dataclass(frozen=True)
class Trial:
    experiment: str  # module name in tools.experiments
    key: str  # unique within the experiment: "three-windows/seed1000"
    params: dict[str, Any] = field(default_factory=dict)
    out: str = "."  # folder for this trial's files
    seconds: float = 0.0  # simulated seconds it plans to run (the progress bar's share)


class TrialError(RuntimeError):
    """A trial failed while running: not a usage error, whatever it raised inside."""


def run_one(trial: Trial) -> dict:
    """Run one trial in this process: the experiment module's `run(trial)`."""
    module = importlib.import_module(f"tools.experiments.{trial.experiment}")
    _current.append(trial.key)
    try:
        return module.run(trial)
    except Exception as exc:
        raise TrialError(f"trial {trial.experiment} {trial.key} failed: {exc!r}") from exc
    finally:
        _current.pop()


class Progress:
    """An experiment's progress in simulated seconds, which every trial reports as it runs
    (tools.daemon.progress), so that the estimate holds when trials differ in length: a tqdm
    bar on a terminal, a line per finished trial otherwise. A trial that ends early is
    topped up to its planned length when it finishes."""

    def __init__(self, trials: Sequence[Trial], enabled: bool = True, stream=None):
        self.stream = stream or sys.stderr
        self.planned = {t.key: max(t.seconds, 1.0) for t in trials}
        self.reported = dict.fromkeys(self.planned, 0.0)
        self.enabled = enabled
        self.tty = enabled and hasattr(self.stream, "isatty") and self.stream.isatty()
        self.done, self.t0 = 0, time.perf_counter()
        self._lock = threading.Lock()
        self.bar = tqdm(total=sum(self.planned.values()), unit="s", file=self.stream,
                        dynamic_ncols=True, disable=not self.tty,
                        bar_format="{n:.0f}/{total:.0f} simulated s |{bar}| {elapsed} elapsed, "
                                   "about {remaining} left{postfix}")

    def ran(self, key: str, seconds: float) -> None:
        """`seconds` more of trial `key` were simulated (capped at its plan)."""
        with self._lock:
            step = min(seconds, self.planned[key] - self.reported[key])
            if step > 0:
                self.reported[key] += step
                self.bar.update(step)

    def finished(self, key: str) -> None:
        self.ran(key, self.planned[key])
        self.done += 1
        if self.tty:
            self.bar.set_postfix_str(f"{self.done}/{len(self.planned)} trials, last {key}")
        elif self.enabled:
            elapsed = time.perf_counter() - self.t0
            share = sum(self.reported.values()) / self.bar.total
            left = elapsed * (1 - share) / share if share else 0.0
            print(f"{self.done}/{len(self.planned)} trials ({key}), {_clock(elapsed)} elapsed, "
                  f"about {_clock(left)} left", file=self.stream, flush=True)

    def close(self) -> None:
        self.bar.close()


def _clock(seconds: float) -> str:
    m, s = divmod(int(round(seconds)), 60)
    return f"{m}:{s:02d}"


_current: list[str] = []  # the trial this process runs, for its ticks


def _reporting(queue) -> None:
    """A pool worker's initializer: its trials' ticks go to the parent through `queue`."""
    run_progress.listen(lambda tick: queue.put((_current[-1], tick.seconds)) if _current else None)


def _collect(queue, bar: Progress) -> None:
    """The parent's side of the pool's ticks, until it gets None."""
    while (item := queue.get()) is not None:
        bar.ran(*item)


def run_trials(trials: Sequence[Trial], jobs: int = 1, progress: bool = True) -> list[dict]:
    """Every trial's result, in the order of `trials`. `jobs` 1 runs them here; more run them
    on a pool of that many processes (spawned: no threads or open buses are forked)."""
    if jobs < 1:
        raise ValueError(f"--jobs must be at least 1, not {jobs}")
    bar = Progress(trials, enabled=progress)
    results: list[dict | None] = [None] * len(trials)
    try:
        if jobs == 1 or len(trials) <= 1:
            stop = run_progress.listen(lambda tick: bar.ran(_current[-1], tick.seconds))
            try:
                for i, trial in enumerate(trials):
                    results[i] = run_one(trial)
                    bar.finished(trial.key)
            finally:
                stop()
            return results  # type: ignore[return-value]
        context = multiprocessing.get_context("spawn")
        ticks = context.Queue()
        collector = threading.Thread(target=_collect, args=(ticks, bar), daemon=True)
        collector.start()
        try:
            with ProcessPoolExecutor(max_workers=min(jobs, len(trials)), mp_context=context,
                                     initializer=_reporting, initargs=(ticks,)) as pool:
                futures = {pool.submit(run_one, trial): i for i, trial in enumerate(trials)}
                for future in as_completed(futures):
                    i = futures[future]
                    results[i] = future.result()
                    bar.finished(trials[i].key)
        finally:
            ticks.put(None)
            collector.join(timeout=5)
        return results  # type: ignore[return-value]
    finally:
        bar.close()
