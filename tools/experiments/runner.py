"""Trials as independent tasks on a local process pool or on Ray, with a progress bar.

A `Trial` is plain data (the experiment's name, a key, JSON-able parameters, an output
folder). `run_trials` hands each to `run_timed` in a worker, which imports the experiment and
runs it: nothing but the trial goes out and nothing but its `Outcome` (result or error, wall
time) comes back, so the local pool and Ray (ray_engine.py) take the same trials and give the
same results.
"""

from __future__ import annotations

import multiprocessing
import sys
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed

from tqdm import tqdm

from tools.daemon import progress as run_progress

from .trial import Outcome, Trial, TrialError, current as _current, run_timed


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
        self.done, self.errors, self.t0 = 0, 0, time.perf_counter()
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
        self._ended(key, "")

    def failed(self, key: str, error: str) -> None:
        """Trial `key` raised `error`: counted, and said at once."""
        self.errors += 1
        self._ended(key, f" FAILED: {error}")

    def _ended(self, key: str, why: str) -> None:
        self.ran(key, self.planned[key])
        self.done += 1
        failed = f", {self.errors} failed" if self.errors else ""
        if self.tty:
            if why:
                self.bar.write(f"{key}{why}", file=self.stream)
            self.bar.set_postfix_str(f"{self.done}/{len(self.planned)} trials{failed}, last {key}")
        elif self.enabled:
            elapsed = time.perf_counter() - self.t0
            share = sum(self.reported.values()) / self.bar.total
            left = elapsed * (1 - share) / share if share else 0.0
            print(f"{self.done}/{len(self.planned)} trials{failed} ({key}{why}), "
                  f"{_clock(elapsed)} elapsed, about {_clock(left)} left", file=self.stream,
                  flush=True)

    def close(self) -> None:
        self.bar.close()


def _clock(seconds: float) -> str:
    m, s = divmod(int(round(seconds)), 60)
    return f"{m}:{s:02d}"




def _reporting(queue) -> None:
    """A pool worker's initializer: its trials' ticks go to the parent through `queue`."""
    run_progress.listen(lambda tick: queue.put((_current[-1], tick.seconds)) if _current else None)


def _collect(queue, bar: Progress) -> None:
    """The parent's side of the pool's ticks, until it gets None."""
    while (item := queue.get()) is not None:
        bar.ran(*item)


ENGINES = ("local", "ray")


def run_trials(trials: Sequence[Trial], jobs: int = 1, progress: bool = True, *,
               engine: str = "local", ray_address: str | None = None,
               on_outcome: Callable[[Trial, Outcome], None] | None = None,
               keep_going: bool = False) -> list[dict | None]:
    """Every trial's result, in the order of `trials`. `jobs` 1 runs them here; more run them
    on a pool of that many processes (spawned: no threads or open buses are forked), or, with
    `engine` "ray", as Ray tasks (tools/experiments/ray_engine.py). `on_outcome(trial,
    outcome)` is called here as each one finishes. A trial that raises does not stop the
    others: once they have finished, TrialError names every failed trial and its error; with
    `keep_going` its result is None instead."""
    if jobs < 1:
        raise ValueError(f"--jobs must be at least 1, not {jobs}")
    if engine not in ENGINES:
        raise ValueError(f"--engine must be one of {', '.join(ENGINES)}, not {engine!r}")
    if ray_address is not None and engine != "ray":
        raise ValueError("--ray-address is for --engine ray")
    bar = Progress(trials, enabled=progress)
    results: list[dict | None] = [None] * len(trials)
    failed: list[str] = []

    def finished(i: int, outcome: Outcome) -> None:
        trial = trials[i]
        results[i] = outcome.result
        if outcome.error is not None:
            failed.append(f"{trial.experiment} {trial.key}: {outcome.error}")
            bar.failed(trial.key, outcome.error)
        else:
            bar.finished(trial.key)
        if on_outcome is not None:
            on_outcome(trial, outcome)

    try:
        if engine == "ray":
            from .ray_engine import run_on_ray
            run_on_ray(trials, jobs, ray_address, finished)
        elif jobs == 1 or len(trials) <= 1:
            _run_here(trials, bar, finished)
        else:
            _run_on_pool(trials, jobs, bar, finished)
    finally:
        bar.close()
    if failed and not keep_going:
        raise TrialError(f"{len(failed)} of {len(trials)} trials failed: " + "; ".join(failed))
    return results


def _run_here(trials: Sequence[Trial], bar: Progress, finished) -> None:
    stop = run_progress.listen(lambda tick: bar.ran(_current[-1], tick.seconds))
    try:
        for i, trial in enumerate(trials):
            finished(i, run_timed(trial))
    finally:
        stop()


def _stop_pool(pool: ProcessPoolExecutor, grace: float = 10.0) -> None:
    """Cancel what has not started and see the workers gone: a Ctrl-C reached them too, so
    they are ending their trials (their logs closed); any still there after `grace` seconds
    is terminated."""
    workers = list(getattr(pool, "_processes", {}).values())  # no public handle on them
    pool.shutdown(wait=False, cancel_futures=True)
    end = time.monotonic() + grace
    for w in workers:
        w.join(max(0.0, end - time.monotonic()))
        if w.is_alive():
            w.terminate()
            w.join(1.0)


def _run_on_pool(trials: Sequence[Trial], jobs: int, bar: Progress, finished) -> None:
    context = multiprocessing.get_context("spawn")
    ticks = context.Queue()
    collector = threading.Thread(target=_collect, args=(ticks, bar), daemon=True)
    collector.start()
    try:
        with ProcessPoolExecutor(max_workers=min(jobs, len(trials)), mp_context=context,
                                 initializer=_reporting, initargs=(ticks,)) as pool:
            futures = {pool.submit(run_timed, trial): i for i, trial in enumerate(trials)}
            try:
                for future in as_completed(futures):
                    finished(futures[future], future.result())
            except BaseException:  # Ctrl-C, or a worker lost: drop what has not started
                _stop_pool(pool)
                raise
    finally:
        ticks.put(None)
        collector.join(timeout=5)
