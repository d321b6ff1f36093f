"""Controllers by name from TOML constants: what they build, and how bad input is refused."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.registry import available, build, describe, from_toml, from_toml_text
from controller.observation import Observation

PAPER = {"serpenoid", "single-amplitude", "three-windows", "six-windows", "nine-windows", "cpg",
         "cpg-force", "torsional-windows", "hexapod-anti-compliant"}


def test_every_controller_of_the_paper_is_there_and_runs():
    assert PAPER <= set(available())
    for name in available():
        ctl = build(name)
        assert ctl.name == name and ctl.robot == describe(name).robot
        theta = ctl.reset()
        assert theta.shape == (ctl.n_joints,) == ((12,) if ctl.robot == "hexapod12" else (18,))
        for _ in range(50):
            theta = ctl.step(Observation.of_torque(np.full(ctl.n_joints, 0.1)), 0.01)
        assert np.all(np.isfinite(theta))
        assert ctl.sigma_d.shape == ctl.sigma_0.shape == ctl.force.shape == (len(ctl.names),)


def test_wave_constants_default_to_the_papers():
    for name in PAPER - {"hexapod-anti-compliant"}:
        keys = describe(name).keys
        assert (keys["eta"].default, keys["amplitude"].default, keys["omega"].default) == (1.5, 1.0, 1.0)


def test_open_loop_serpenoid_is_eq11_on_the_in_plane_joints():
    ctl = build("serpenoid", {"omega": 0.5})
    ctl.reset()
    s = 2 * math.pi * np.arange(9) / 9
    for k in range(1, 20):
        theta = ctl.step(Observation.of_torque(np.zeros(18)), 0.05)
        np.testing.assert_allclose(theta[0::2], np.sin(1.5 * s - 0.5 * 0.05 * k), atol=1e-12)
        assert np.all(theta[1::2] == 0)


def test_window_counts_and_placements():
    three, six, nine = (build(n, {"omega": 0.0}).shape.inner for n in
                        ("three-windows", "six-windows", "nine-windows"))
    np.testing.assert_allclose(three.windows.centres(0), [math.pi / 3, math.pi, 5 * math.pi / 3])
    np.testing.assert_allclose(six.windows.centres(0), math.pi / 3 * np.arange(6))
    np.testing.assert_allclose(nine.windows.centres(0), nine.s)  # one per joint


def test_torsional_windows_are_compliant_in_phi_only_by_default():
    ctl = build("torsional-windows", {"omega": 0.0})
    assert ctl.names == ("A1", "A2", "A3", "phi1", "phi2", "phi3")
    np.testing.assert_array_equal(ctl.dynamics.compliant, [False] * 3 + [True] * 3)
    both = build("torsional-windows", {"compliant": ["A1", "A2", "A3", "phi1", "phi2", "phi3"]})
    assert both.dynamics.compliant.all()


def test_hexapod_is_anti_compliant_with_its_gravity_feed_forward():
    ctl = build("hexapod-anti-compliant", {"gravity": [0.1] * 6, "amplitude": 0.4})
    assert ctl.dynamics.force_law.sign == -1.0
    np.testing.assert_allclose(ctl.sigma_0, 0.4)
    np.testing.assert_allclose(ctl.dynamics.force_law.gravity, 0.1)


def test_toml_file_builds_and_unknown_keys_are_named(tmp_path):
    good = tmp_path / "nine.toml"
    good.write_text('controller = "nine-windows"\nstiffness = 8.0\nfriction_offset = 0.01\n')
    ctl = from_toml(good)
    assert ctl.name == "nine-windows"
    np.testing.assert_allclose(ctl.dynamics.stiffness, 8.0)
    with pytest.raises(ValueError, match=r"unknown key 'stiffnes'.*valid keys: .*stiffness"):
        from_toml_text('controller = "nine-windows"\nstiffnes = 8.0\n')
    with pytest.raises(ValueError, match=r"unknown controller 'ten-windows'; valid: serpenoid"):
        build("ten-windows")
    with pytest.raises(ValueError, match="no `controller"):
        from_toml_text('stiffness = 1.0\n')
    with pytest.raises(ValueError, match="cannot read"):
        from_toml(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text('controller = "cpg"\ncoupling = \n')
    with pytest.raises(ValueError, match="bad.toml"):
        from_toml(bad)


@pytest.mark.parametrize("key,value,match", [
    ("eta", "fast", "eta must be a number"),
    ("stiffness", [1.0, "x"], "stiffness must be a number or a list"),
    ("stiffness", [1.0, 2.0], r"give one value or 3"),
    ("mass", -1.0, "mass must be positive"),
    ("modules", 17, "even number"),
    ("modules", 2.5, "positive whole number"),
    ("compliant", ["A4"], "no parameter A4"),
    ("normalise", 1, "true or false"),
    ("psi", math.nan, "psi must be a number"),
])
def test_bad_values_name_the_key(key, value, match):
    with pytest.raises(ValueError, match=match):
        build("three-windows", {key: value})


def test_docs_list_every_controller_and_key():
    from pathlib import Path
    doc = (Path(__file__).resolve().parents[1] / "docs" / "controller.md").read_text()
    for name in available():
        assert f"`{name}`" in doc, f"docs/controller.md does not describe {name}"
        for key in describe(name).keys:
            assert f"`{key}`" in doc, f"docs/controller.md does not describe the key {key}"
