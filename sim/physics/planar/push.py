"""A push on the planar snake: a hand pressing on one link for a while (the experiments'
presses, `sea sim --push`)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Push:
    """A force (N) on link `link` at its centre from t = start to t = end. `frame` "world"
    holds its direction fixed; "link" gives it in the link's own axes (x along the link towards
    the head, y to its left), so it turns with the link, as a hand pressing on the body does."""

    link: int
    force: tuple[float, float]
    start: float
    end: float
    frame: str = "world"

    def __post_init__(self):
        if self.frame not in ("world", "link"):
            raise ValueError(f"a push's frame is world or link, not {self.frame!r}")
