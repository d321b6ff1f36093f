"""The physics backends: the interface, the ideal joints, the planar world (pymunk) and the 3-D
worlds (MuJoCo)."""
