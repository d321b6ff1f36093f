"""What every 3-D robot model gives each module's joint j0..j{N-1}: a `motor` actuator a{i}
(gear 1, unlimited) through which the backend applies the spring's torque k (theta_m - theta),
and two sensors, the joint's angle q{i} and the actuator's force f{i}; and each module's IMU:
a site imu{i} on its body, with MuJoCo's own gyro g{i} and accelerometer acc{i} on it."""

from __future__ import annotations

import mujoco


def add_drives(spec: mujoco.MjSpec, n_joints: int) -> None:
    """Add the actuator and the two sensors of joints j0..j{n_joints - 1} to `spec`."""
    for i in range(n_joints):
        actuator = spec.add_actuator(name=f"a{i}", target=f"j{i}",
                                     trntype=mujoco.mjtTrn.mjTRN_JOINT,
                                     ctrllimited=mujoco.mjtLimited.mjLIMITED_FALSE)
        actuator.set_to_motor()
    for i in range(n_joints):
        spec.add_sensor(name=f"q{i}", type=mujoco.mjtSensor.mjSENS_JOINTPOS,
                        objtype=mujoco.mjtObj.mjOBJ_JOINT, objname=f"j{i}")
        spec.add_sensor(name=f"f{i}", type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
                        objtype=mujoco.mjtObj.mjOBJ_ACTUATOR, objname=f"a{i}")


def add_imu(body: mujoco.MjsBody, spec: mujoco.MjSpec, i: int, pos) -> None:
    """Module i's IMU: a site at `pos` in its body's frame (axes the body's), with a gyro and
    an accelerometer (sim.module.imu adds a real part's errors to what they read)."""
    body.add_site(name=f"imu{i}", pos=list(pos), size=[0.004, 0, 0])
    spec.add_sensor(name=f"g{i}", type=mujoco.mjtSensor.mjSENS_GYRO,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname=f"imu{i}")
    spec.add_sensor(name=f"acc{i}", type=mujoco.mjtSensor.mjSENS_ACCELEROMETER,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname=f"imu{i}")
