"""The per-cycle channels of a run's log and their JSON schemas, built from the frame table's
declared readings (sea_modules.protocol.READINGS), each by the one function that writes it:
`/joints` (the mandatory readings and the setpoints), `/imu` (the optional ones: each module's
gyro and accelerometer) and `/chassis` (the estimate of where the body points). The daemon's
loop and `sea sim --live` both write `/joints` through `joints_message`."""

from __future__ import annotations

import numpy as np

from sea_modules.protocol import READINGS

_NUMBER = {"type": "number"}
_NAMES = {"type": "array", "items": {"type": "string"}}
_FLAGS = {"type": "array", "items": {"type": "boolean"}}
JOINTS = tuple(r for r in READINGS if not r.optional)  # position, deflection, torque, status
IMU = tuple(r for r in READINGS if r.optional and r.axes == "module")  # gyro, accel
CHASSIS = ("roll", "pitch", "yaw", "roll_rate", "pitch_rate", "yaw_rate", "heading")


def _column(reading) -> dict:
    """A reading's schema: a number per module, or an [x, y, z] per module, with its unit."""
    item = {"type": "integer"} if reading.axes == "bits" else _NUMBER
    if reading.width > 1:
        item = {"type": "array", "items": _NUMBER, "minItems": reading.width,
                "maxItems": reading.width}
    about = reading.comment + (f", {reading.unit}" if reading.unit else "")
    if reading.axes == "module":
        about += ", in the module's own frame (x, y, z)"
    return {"type": "array", "items": item, "description": about}


def schemas() -> dict[str, dict]:
    """The JSON schemas of /joints, /imu and /chassis."""
    joints = {"names": _NAMES, "setpoint": {"type": "array", "items": _NUMBER,
                                            "description": "the setpoints sent, rad"}}
    joints.update({r.name: _column(r) for r in JOINTS})
    joints.update(fresh={**_FLAGS, "description": "FEEDBACK of this cycle came, valid"},
                  phase={"type": "string", "description": "run (control) or stop (ramp-out)"})
    imu = {"names": _NAMES, **{r.name: _column(r) for r in IMU},
           "fresh": {**_FLAGS, "description": "this cycle's IMU sample came, both frames"}}
    chassis = {k: {"type": "number", "description": ("rad/s" if k.endswith("rate") else "rad")
                   + (" (unwrapped, from the starting heading)" if k == "yaw" else "")
                   + (" (the body's mean axis, unwrapped, from the start)" if k == "heading"
                      else "")}
               for k in CHASSIS}
    chassis["modules"] = {"type": "integer", "description": "modules whose IMU made it"}
    return {"/joints": {"title": "sea.Joints", "type": "object", "properties": joints},
            "/imu": {"title": "sea.Imu", "type": "object", "properties": imu},
            "/chassis": {"title": "sea.Chassis", "type": "object", "properties": chassis,
                         "description": "the virtual chassis's orientation, estimated on "
                                        "the host from the bus (docs/estimation.md)"}}


def joints_message(names: list[str], values, fresh, phase: str,
                   setpoint: np.ndarray | None = None) -> dict:
    """A /joints record: each mandatory reading by module (`values` by reading name), the
    setpoints sent (None: none, as `sea sim` has), the fresh mask and the phase."""
    out = {"names": names}
    if setpoint is not None:
        out["setpoint"] = np.asarray(setpoint).tolist()
    for r in JOINTS:
        if r.name in values:
            out[r.name] = np.asarray(values[r.name]).tolist()
    if fresh is not None:
        out["fresh"] = np.asarray(fresh).tolist()
    out["phase"] = phase
    return out


def imu_message(names: list[str], fb) -> dict:
    """A /imu record from a cycle's feedback (sea_modules.records.Feedback)."""
    out = {"names": names}
    fresh = np.ones(len(names), dtype=bool)
    for r in IMU:
        out[r.name] = fb[r.name].tolist()
        fresh &= fb.received[r.name]
    out["fresh"] = fresh.tolist()
    return out


def chassis_message(chassis) -> dict:
    """A /chassis record (controller.estimation.Chassis)."""
    return chassis.as_dict()
