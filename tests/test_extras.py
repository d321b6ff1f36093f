"""The core install (the driver, the controllers, the daemon, `sea`) works without the [sim]
and [plot] extras, and says which extra a command needs when it needs one."""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXTRA_ONLY = {"pymunk", "mujoco", "matplotlib", "PIL"}  # importable names the extras bring

# runs `sea` with the extras' packages made unimportable, as on a core install
BLOCKED = """
import importlib.abc, runpy, sys
class Blocker(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {blocked!r}:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
sys.meta_path.insert(0, Blocker())
sys.argv = ["sea"] + sys.argv[1:]
runpy.run_module("tools.cli", run_name="__main__")
"""


def test_the_core_dependencies_leave_the_simulators_and_plots_to_extras():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    core = " ".join(project["dependencies"])
    for name in ("pymunk", "mujoco", "matplotlib"):
        assert name not in core
    extras = project["optional-dependencies"]
    assert any("pymunk" in d for d in extras["sim"]) and any("mujoco" in d for d in extras["sim"])
    assert any("matplotlib" in d for d in extras["plot"])


def _sea_without_extras(tmp_path, *args):
    script = BLOCKED.format(blocked=EXTRA_ONLY)
    return subprocess.run([sys.executable, "-c", script, *args], cwd=tmp_path, text=True,
                          capture_output=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})


def test_sea_runs_on_the_core_and_names_the_extra_a_command_needs(tmp_path):
    done = _sea_without_extras(tmp_path, "control", "--sim", "ideal", "--duration", "0.5",
                               "--ramp", "0.1", "--log", "run.mcap")
    assert done.returncode == 0, done.stderr
    done = _sea_without_extras(tmp_path, "log", "info", "run.mcap")
    assert done.returncode == 0 and "finished" in done.stdout
    for args, extra in ((("control", "--sim", "pegs:1"), "sim"),
                        (("experiment", "fig9"), "sim"),
                        (("log", "plot", "run.mcap", "--preset", "shape", "-o", "a.png"),
                         "plot")):
        done = _sea_without_extras(tmp_path, *args)
        assert done.returncode == 3 and f"shape-compliance[{extra}]" in done.stderr, args
        assert "Traceback" not in done.stderr


@pytest.mark.slow
def test_the_core_installs_into_a_fresh_venv_and_runs(tmp_path):
    """pip install of the package without extras (from the package index), then the daemon on
    the ideal embedded modules."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=120)
    pip = subprocess.run([str(venv / "bin" / "pip"), "install", "-q", str(ROOT)],
                         capture_output=True, text=True, timeout=600)
    assert pip.returncode == 0, pip.stderr
    listed = subprocess.run([str(venv / "bin" / "pip"), "list"], capture_output=True, text=True)
    for name in ("pymunk", "mujoco", "matplotlib"):
        assert name not in listed.stdout.lower()
    sea = str(venv / "bin" / "sea")
    done = subprocess.run([sea, "control", "--sim", "ideal", "--duration", "0.5"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    done = subprocess.run([sea, "control", "--sim", "pegs:1"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 3 and "shape-compliance[sim]" in done.stderr
