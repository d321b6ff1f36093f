"""What `sea` says when an expected failure stops a command: one line that names the cause and
what to do, and an exit code for its class (README, "Exit codes"):

    0  success
    1  the run failed its purpose: a safe stop, a lost module, a failed check
    2  bad usage: an option, a value, an input file that is not what it should be
    3  the environment: a bus that cannot be opened, no modules answering, a missing vendor
       library or extra, no hub, a port in use, a path that cannot be written

`sea --debug ...` prints the traceback as well.
"""

from __future__ import annotations

import errno
import os

from sea_modules import BusUnavailable, DiscoveryError

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_ENVIRONMENT = 0, 1, 2, 3

# the optional parts, by the module a missing import names (pyproject.toml's extras)
EXTRAS = {"pymunk": "sim", "mujoco": "sim", "matplotlib": "plot", "PIL": "plot"}


class EnvironmentProblem(Exception):
    """Something outside the command stops it (exit 3); the message says what to do."""


def explain(exc: BaseException) -> tuple[int, str]:
    """(exit code, one-line message) for an exception that stopped a command."""
    cause = exc
    while cause is not None:  # an extra missing inside a trial is still an extra missing
        if isinstance(cause, ModuleNotFoundError) and (cause.name or "").split(".")[0] in EXTRAS:
            exc = cause
            break
        cause = cause.__cause__
    if isinstance(exc, (BusUnavailable, DiscoveryError, EnvironmentProblem)):
        return EXIT_ENVIRONMENT, str(exc)
    if isinstance(exc, ModuleNotFoundError) and (exc.name or "").split(".")[0] in EXTRAS:
        extra = EXTRAS[exc.name.split(".")[0]]
        return EXIT_ENVIRONMENT, (f"this needs {exc.name}, in the [{extra}] extra: "
                                  f"pip install 'shape-compliance[{extra}]'")
    if isinstance(exc, (ValueError, OverflowError)):
        return EXIT_USAGE, str(exc)
    if isinstance(exc, OSError):
        return EXIT_ENVIRONMENT, _os_error(exc)
    if isinstance(exc, RuntimeError):
        return EXIT_FAILED, str(exc)
    if isinstance(exc, KeyboardInterrupt):
        return EXIT_FAILED, "interrupted"
    return EXIT_FAILED, (f"unexpected error: {type(exc).__name__}: {exc} (a bug: run again "
                         "with `sea --debug` for the traceback, and report it)")


def _os_error(exc: OSError) -> str:
    """An OSError as the path or port it concerns and what to do about it."""
    what = exc.strerror or str(exc)
    if exc.filename is not None:
        if exc.errno == errno.ENOENT:
            return f"{exc.filename}: {what} (does its folder exist?)"
        return f"{exc.filename}: {what}"
    if exc.errno == errno.EADDRINUSE:
        return f"{what}: another program (another hub?) listens on that port; choose another"
    if exc.errno == errno.ECONNREFUSED:
        return f"{what}: nothing listens there (is `sea bus hub` running?)"
    return what


def writable(path: str) -> str:
    """`path`, checked to be a file that can be created: its folder exists and is one. Raises
    EnvironmentProblem before any work starts, rather than at its end."""
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise EnvironmentProblem(f"cannot write {path}: the folder {folder} does not exist")
    if os.path.isdir(path):
        raise EnvironmentProblem(f"cannot write {path}: it is a folder")
    if not os.access(folder, os.W_OK):
        raise EnvironmentProblem(f"cannot write {path}: {folder} is not writable")
    return path
