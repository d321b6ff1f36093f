"""Trials as Ray tasks: `sea experiment ... --engine ray [--ray-address ADDR]`.

With `--ray-address` the trials go to that cluster (`ray start --head` on one machine,
`ray start --address HEAD:6379` on the others), which must have this package installed on
every node (docs/experiments.md). Without one, Ray is started for the command alone and stopped
when it ends: a local instance with `--jobs` CPUs and no dashboard.

That local instance runs in a process of its own, inside a network namespace that holds
nothing but a loopback interface (`unshare --net --map-root-user`, Linux): Ray 2.61's servers
(GCS, raylet, workers) listen on every interface whatever node address they are given, and the
namespace is what keeps them on 127.0.0.1. It is a PID namespace too, with that process as its
init: when it ends, the kernel ends everything Ray started in it (Ray's dashboard and runtime-env
agents outlive `ray.shutdown()` by seconds to tens of seconds on a busy machine), so nothing is
left running whatever way the command stops. Where no such namespace can be made, the command
says so and starts nothing. The process gets the trials on its stdin and sends each `Outcome`
back on its stdout as it finishes (pickles). Ctrl-C reaches it with the rest of the terminal's
process group: it cancels every task not yet finished and stops Ray.

Each trial is one task of one CPU running `run_timed`. The same trial gives the same numbers
here as on the local pool: a lockstep run depends only on its parameters
(tests/test_sweep.py compares the rows).
"""

from __future__ import annotations

import os
import pickle
import signal
import socket
import struct
import subprocess
import sys
import tempfile
from collections.abc import Callable, Sequence

from .trial import Outcome, Trial, run_timed

LOOPBACK = "127.0.0.1"
# --kill-child: should unshare itself be killed, its child (the namespace's init) goes too
NAMESPACE = ("unshare", "--net", "--pid", "--fork", "--mount-proc", "--kill-child",
             "--map-root-user")


def _ray():
    try:
        import ray
    except ImportError:
        raise RuntimeError("--engine ray needs Ray: pip install 'shape-compliance[cluster]'") \
            from None
    return ray


def run_on_ray(trials: Sequence[Trial], jobs: int, address: str | None,
               finished: Callable[[int, Outcome], None]) -> None:
    """Run every trial as a task; `finished(index, outcome)` here as each one ends."""
    if address:
        _run(trials, jobs, address, finished)
    else:
        _run_in_namespace(trials, jobs, finished)


def _run(trials: Sequence[Trial], jobs: int, address: str | None,
         finished: Callable[[int, Outcome], None]) -> None:
    ray = _ray()
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # nothing reported home from a lab
    owned = not ray.is_initialized()
    if owned:
        if address:
            ray.init(address=address, log_to_driver=False, configure_logging=False)
        else:
            ray.init(num_cpus=jobs, include_dashboard=False, _node_ip_address=LOOPBACK,
                     log_to_driver=False, configure_logging=False)
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(run_timed)
        pending = {task.remote(trial): i for i, trial in enumerate(trials)}
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    finished(pending.pop(ref), ray.get(ref))
        except BaseException:  # Ctrl-C (or the cluster lost): stop what is still out there
            for ref in pending:
                ray.cancel(ref, force=True)
            raise
    finally:
        if owned:
            ray.shutdown()


def _run_in_namespace(trials: Sequence[Trial], jobs: int,
                      finished: Callable[[int, Outcome], None]) -> None:
    _ray()  # missing: say so here, not from inside the namespace
    with tempfile.TemporaryFile() as err:
        try:
            proc = subprocess.Popen([*NAMESPACE, sys.executable, "-m", __name__],
                                    stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=err)
        except FileNotFoundError:
            raise RuntimeError(_no_namespace("the unshare command (util-linux) is not here")) \
                from None
        got = 0
        try:
            pickle.dump((list(trials), jobs), proc.stdin)
            proc.stdin.close()
            while True:
                try:
                    item = pickle.load(proc.stdout)
                except EOFError:
                    break
                finished(*item)
                got += 1
        except BaseException:
            _stop(proc)
            raise
        code = proc.wait()
        if code != 0 or got != len(trials):
            err.seek(0)
            tail = err.read().decode(errors="replace").strip().splitlines()[-8:]
            why = "\n  ".join(tail) or f"exit code {code}"
            if code == 1 and any("unshare" in line for line in tail):
                raise RuntimeError(_no_namespace(why))
            raise RuntimeError(f"the local Ray instance stopped after {got} of {len(trials)} "
                               f"trials:\n  {why}")


def _stop(proc: subprocess.Popen) -> None:
    """The namespace's process, after a Ctrl-C here: it had the signal too; give it time to
    cancel its tasks and stop Ray, then make sure."""
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def _no_namespace(why: str) -> str:
    return ("--engine ray without --ray-address starts Ray in a network namespace of its own, "
            "so that its servers listen on 127.0.0.1 only (Ray's listen on every interface), "
            f"and none could be made here: {why}. Start Ray yourself (`ray start --head`, "
            "which listens on every interface) and pass --ray-address, or use --engine local")


SIOCGIFFLAGS, SIOCSIFFLAGS, IFF_UP = 0x8913, 0x8914, 0x1


def _loopback_up() -> None:
    """A new network namespace's loopback interface starts down: bring it up."""
    import fcntl  # Linux's, as the namespace is
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        req = struct.pack("16sH", b"lo", 0)
        flags = struct.unpack("16sH", fcntl.ioctl(s, SIOCGIFFLAGS, req)[:18])[1]
        fcntl.ioctl(s, SIOCSIFFLAGS, struct.pack("16sH", b"lo", flags | IFF_UP))


def main() -> int:
    """Inside the namespace: the trials from stdin, their outcomes to stdout."""
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    _loopback_up()
    trials, jobs = pickle.load(sys.stdin.buffer)
    out = os.fdopen(os.dup(1), "wb")  # the outcomes' own pipe; anything else printed, by
    os.dup2(2, 1)  # Ray or by its C++ parts, goes to stderr instead

    def send(i: int, outcome: Outcome) -> None:
        pickle.dump((i, outcome), out)
        out.flush()
    try:
        _run(trials, jobs, None, send)
    except KeyboardInterrupt:
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
