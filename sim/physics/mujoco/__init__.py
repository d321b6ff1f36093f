"""The 3-D worlds of sections IV-C and V in MuJoCo: the snake on a rock or a rock pile, the
hexapod on a rising platform. Import the parts (`sim.physics.mujoco.backend`, `.model`, `.worlds`):
this package imports MuJoCo only when one of them is."""
