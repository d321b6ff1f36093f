"""The substeps of one control period in 3-D: each physics step sets the platform's height,
runs the motor servo (`SeaMotors.drive`), puts the spring torque k (theta_m - theta) on the
actuators, calls `mj_step`, reads the joint angles, back-drives the motors and adds the IMUs'
readings to their sums (the backend averages them over the period).

Two implementations give the same results, bit for bit (tests/test_mujoco_substeps.py):
- `numpy_period`, the reference: the motor model in numpy, MuJoCo through its bindings;
- `CompiledPeriod`, the same loop in C (`_substeps.c`, built by setup.py when a compiler is
  there), one call per period, calling the `mj_step` of the library the bindings loaded.
  SEA_SIM_NUMPY=1 switches it off (sim.compiled).
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import mujoco
import numpy as np

from ... import compiled

try:
    from . import _substeps
except ImportError:  # built without a C compiler
    _substeps = None


def _mj_step_address() -> int | None:
    """mj_step in the MuJoCo library that the bindings load (shipped inside the package)."""
    here = Path(mujoco.__file__).parent
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll"):
        for path in sorted(here.glob(pattern)):
            try:
                return ctypes.cast(ctypes.CDLL(str(path)).mj_step, ctypes.c_void_p).value
            except (OSError, AttributeError):
                continue
    return None


_ADDRESS = _mj_step_address() if _substeps is not None else None
if _ADDRESS is not None:
    _substeps.bind(_ADDRESS)


def compiled_available() -> bool:
    return _ADDRESS is not None and compiled.wanted()


def numpy_period(backend, theta: np.ndarray, steps: int, h: float) -> np.ndarray:
    """`steps` substeps of h seconds from joint angles theta; returns the last angles."""
    model, data, motors, k, qadr = backend.model, backend.data, backend.motors, backend.k, \
        backend._qadr
    for i, z in enumerate(backend.slab_heights(steps, h)):
        if z is not None:  # the slab's top, flush with the floor until it rises
            data.mocap_pos[0, 2] = z
        data.ctrl[:] = k * (motors.drive(theta, h) - theta)
        mujoco.mj_step(model, data)
        theta = data.qpos[qadr]
        motors.backdrive(theta)
        backend._imu_sum += data.sensordata[backend._imu_adr]
    return theta


class CompiledPeriod:
    def __init__(self, backend):
        self.backend = backend
        self._model, self._data = backend.model._address, backend.data._address
        self._qadr = np.ascontiguousarray(backend._qadr, dtype=np.int64)
        self._k = np.ascontiguousarray(backend.k, dtype=float)
        self._none = np.zeros(0)
        self._worker = None  # _substeps.Worker, made at the first period started in it
        self._m = None  # the motor angles of the period started

    def run(self, theta: np.ndarray, steps: int, h: float) -> np.ndarray:
        """The period in the caller's thread: the last joint angles."""
        theta = self.start(theta, steps, h, wait=True)
        self.finish()
        return theta

    def start(self, theta: np.ndarray, steps: int, h: float, wait: bool = False) -> np.ndarray:
        """The period, in the worker's thread (in the caller's with `wait`). Returns the array
        that holds the last joint angles once `finish` has returned; till then nothing may
        touch the model's data, that array or the motors' arrays."""
        be, motors = self.backend, self.backend.motors
        data = be.data
        theta = np.array(theta, dtype=float)
        m = motors.theta_m.copy()  # others may hold the old array, as after a numpy substep
        z = be.slab_heights(steps, h)
        slab = self._none if z[0] is None else np.array(z, dtype=float)
        mocap = data.mocap_pos if len(slab) else self._none
        args = (self._model, self._data, steps, h, motors.servo_rate, motors._any_limp, data.qpos,
                self._qadr, data.ctrl, self._k, mocap, slab, theta, m, motors._sat,
                motors.target, motors.velocity_ff, motors.speed_limit, motors._reach,
                motors._limp, data.sensordata, be._imu_adr, be._imu_sum)
        if wait:
            _substeps.period(*args)
        else:
            if self._worker is None:
                self._worker = _substeps.Worker()
            self._worker.start(*args)
        self._m = m
        return theta

    def finish(self) -> None:
        """Wait for the started period, then give the motors their angles."""
        if self._worker is not None and self._worker.busy:
            self._worker.wait()
        self.backend.motors.theta_m = self._m
