"""The simulated module: its firmware model and what it is made of (the motor, the IMU), as
protocol v1.1 describes it."""
