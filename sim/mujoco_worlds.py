"""Which world specs are 3-D, without importing MuJoCo (it is only needed to run them)."""

KINDS_3D = ("flat", "rock", "rocks", "platform")


def is_3d(spec: str) -> bool:
    return spec.partition(":")[0] in KINDS_3D
