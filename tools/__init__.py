"""Command line (cli), the daemon, the experiments and the log tools (logs): may import every
other package."""

from __future__ import annotations


def version() -> str:
    """The installed package's version, for logs and `sea --version`."""
    from importlib.metadata import PackageNotFoundError, version as installed
    try:
        return installed("shape-compliance")
    except PackageNotFoundError:
        return "unknown (not installed)"
