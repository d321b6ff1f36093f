"""The motor model's compiled end of a period and sensors (sim/module/_motor.c,
sim/module/motor.py) against
its numpy path, on random motor states: the same bits. Then whole runs give the same frames and
the same ground truth with it and without."""

from __future__ import annotations

import contextlib
import copy

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim.module import motor

pytestmark = [pytest.mark.skipif(motor._motor is None,
                                 reason="sim/module/_motor.c is not built (no C compiler at install)"),
              pytest.mark.filterwarnings("ignore::RuntimeWarning")]  # inf and NaN drawn on purpose

values = st.one_of(st.floats(-50.0, 50.0), st.floats(allow_nan=True, allow_infinity=True),
                   st.sampled_from([0.0, -0.0, 1e-300, 7.0 / 20.0]))


@contextlib.contextmanager
def numpy_only():
    """SeaMotors on its numpy path for the duration."""
    kept, motor._motor = motor._motor, None
    try:
        yield
    finally:
        motor._motor = kept


@st.composite
def cases(draw):
    n = draw(st.integers(1, 40))  # across numpy's pairwise-sum block of eight
    col = st.lists(values, min_size=n, max_size=n).map(np.array)
    flags = st.lists(st.booleans(), min_size=n, max_size=n).map(lambda v: np.array(v, bool))
    m = motor.SeaMotors(n, spring_k=draw(st.lists(st.sampled_from([20.0, 5.0, 0.5]),
                                                  min_size=n, max_size=n)))
    m.mode[:] = draw(st.lists(st.sampled_from([0, 1]), min_size=n, max_size=n))
    m.begin()
    m.theta_m = draw(col)
    m._sat = draw(flags)
    m.temperature = np.abs(draw(col)) + 20.0
    m.omega_m, m.saturated = draw(col), draw(flags)
    return m, draw(col), draw(col), draw(st.sampled_from([0.01, 0.002, 1.0 / 3.0]))


def same(a, b) -> bool:
    """Bit for bit, and NaN where numpy has NaN (which NaN, its sign and payload, depends on the
    order an instruction takes its operands in: nothing the model means)."""
    if a.dtype != b.dtype or a.shape != b.shape:
        return False
    if a.dtype != np.float64:
        return a.tobytes() == b.tobytes()
    nan = np.isnan(a)
    return bool(np.array_equal(nan, np.isnan(b))) and a[~nan].tobytes() == b[~nan].tobytes()


def test_the_supplys_sag_sums_the_currents_as_numpy_does():
    """numpy adds |current| pairwise (eight accumulators, then the rest): a plain running sum
    differs from it in the last bit for many arrays of eight modules or more."""
    rng = np.random.default_rng(3)
    for n in list(range(1, 41)) + [127, 128, 129, 300]:
        for _ in range(20):
            m = motor.SeaMotors(n, spring_k=rng.uniform(1.0, 30.0, n))
            m.theta_m = rng.normal(0.0, 0.3, n)
            theta = rng.normal(0.0, 0.3, n)
            got = m.sensors(theta, np.zeros(n)).voltage
            with numpy_only():
                want = m.sensors(theta, np.zeros(n)).voltage
            assert same(got, want), n


@given(cases())
def test_the_end_of_a_period_is_numpys_bits(case):
    m, theta_o, _, dt = case
    plain = copy.deepcopy(m)
    assert m._compiled(theta_o)
    m.end(theta_o, dt)
    with numpy_only():
        plain.end(theta_o, dt)
    for name in ("omega_m", "saturated", "temperature"):
        assert same(getattr(m, name), getattr(plain, name)), name


@given(cases())
def test_the_sensors_are_numpys_bits(case):
    m, theta_o, omega_o, _ = case
    got = m.sensors(theta_o, omega_o)
    with numpy_only():
        want = m.sensors(theta_o, omega_o)
    for name in want.__dataclass_fields__:
        assert same(getattr(got, name), getattr(want, name)), name


def test_the_sensors_are_fresh_arrays_each_time():
    m = motor.SeaMotors(18)
    a = m.sensors(np.zeros(18), np.zeros(18))
    m.theta_m[:] = 1.0
    m.temperature += 5.0
    b = m.sensors(np.zeros(18), np.zeros(18))
    assert a.motor_angle.max() == 0.0 and b.motor_angle.min() == 1.0
    assert a.motor_temperature[0] == 25.0 and b.motor_temperature[0] == 30.0


def test_what_the_kernel_cannot_read_goes_to_numpy():
    """A list, another dtype, a strided view, another length: the numpy path, its results and
    its errors."""
    m = motor.SeaMotors(4)
    m.theta_m = np.array([0.5, -0.5, 0.25, 0.0])
    assert not m._compiled([0.0, 0.0, 0.0, 0.0]) and not m._compiled(np.zeros(4, np.float32))
    theta = np.array([0.1, 0.2, 0.3, 0.4])
    with numpy_only():
        want = m.sensors(theta, np.zeros(4))
    for args in ((theta.tolist(), np.zeros(4, np.float32)),
                 (np.repeat(theta, 2)[::2], np.zeros(8)[::2])):  # not contiguous
        got = m.sensors(*args)
        assert all(same(getattr(got, k), getattr(want, k)) for k in want.__dataclass_fields__)
    with pytest.raises(ValueError, match="broadcast"):
        m.sensors(np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="broadcast"):
        m.end(np.zeros(5), 0.01)


@pytest.mark.parametrize("world", ["pegs:1", "rocks:1"])
def test_whole_runs_are_the_same_with_the_kernel_and_without(world, module_frames):
    """Two seconds of the daemon's embedded simulator: the same frames from the modules (the
    sensors they sample, the heat they report) and the same progress of the body."""
    from controller.registry import build
    from tools.daemon.embedded import Embedded
    from tools.daemon.session import Session, run_session

    def run() -> tuple[list, list]:
        seen = module_frames()  # heartbeats left out: the modules time them on the wall clock
        summary = run_session(Session(build("three-windows"), duration=2.0, ramp=0.5,
                                      sim=Embedded(world)))
        assert summary["exit"] == 0, summary["reason"]
        return seen, [summary[k] for k in ("displacement_m", "path_length_m", "progress_m")]
    compiled = run()
    with numpy_only():
        plain = run()
    assert len(compiled[0]) > 1000 and compiled == plain


def _ideal_run(seed: int, periods: int = 300) -> list[np.ndarray]:
    """An ideal backend (18 joints) under random servo commands, limits that bind, loads and
    limp spells: its state after every period."""
    from sim.physics.backend import IdealBackend
    rng = np.random.default_rng(seed)
    n = 18
    b = IdealBackend(n, spring_k=rng.uniform(2.0, 40.0, n), inertia=rng.uniform(1e-4, 1e-3, n),
                     damping=rng.uniform(0.01, 0.1, n))
    out = []
    for k in range(periods):
        mode = (rng.random(n) > (0.3 if k % 50 > 40 else 0.0)).astype(int)  # limp spells
        b.command(mode, rng.normal(0.0, 0.8, n), rng.normal(0.0, 2.0, n),
                  rng.uniform(0.5, 8.0, n), rng.uniform(0.05, 3.0, n))
        b.external_torque = rng.normal(0.0, 0.3, n) if k % 7 == 0 else np.zeros(n)
        b.step(0.01)
        s = b.sense()
        out += [b.theta_o.copy(), b.omega_o.copy(), b.theta_m.copy(), b.motors.omega_m.copy(),
                b.motors.saturated.copy(), b.motors.temperature.copy(), s.voltage.copy()]
    return out


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_ideal_backends_compiled_period_is_numpys_bits(seed, monkeypatch):
    """IdealBackend.step: the compiled substeps (sim/module/_motor.c ideal_period) and the numpy
    loop
    give the same state after every period, through saturation, speed limits, loads and
    periods with limp joints (those the loop takes)."""
    from sim.physics import backend
    taken = []
    real = backend.IdealBackend._compiled_period
    monkeypatch.setattr(backend.IdealBackend, "_compiled_period",
                        lambda self, *a: taken.append(real(self, *a)) or taken[-1])
    compiled = _ideal_run(seed)
    with numpy_only():
        plain = _ideal_run(seed)
    assert sum(taken[:300]) > 200 and not any(taken[300:])  # the kernel ran, then did not
    assert len(compiled) == len(plain)
    assert all(same(a, b) for a, b in zip(compiled, plain))
    assert any(np.count_nonzero(a) for a in compiled[4::7])  # saturation happened
