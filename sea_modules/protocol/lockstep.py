"""The lockstep contract between a host and an in-process bus whose far side answers at once.

Protocol v1 itself has no notion of "every answer is in": on a real bus, feedback that was lost
can only be waited for until a deadline. A bus whose `send()` returns only after the far side
has acted on the frame (the embedded simulator's) can say more, and declares it by deriving
from `LockstepBus`: it keeps two counts, and the host's driver ends a cycle as soon as every
frame queued for it has been read, so lost feedback costs no wait and a lockstep run with frame
loss stays as fast and as deterministic as one without.
"""

from __future__ import annotations

from abc import ABC, abstractmethod


class LockstepBus(ABC):
    """A python-can bus (mix in beside `can.BusABC`) whose `send()` returns after the far side
    has acted. It keeps `frames_answered`, the frames the far side has queued for the host so
    far, and `frames_read`, the frames handed out so far (by `recv()` or `take_answers()`).

    `take_answers()` hands over, in the sender's thread, every frame queued for the host: the
    driver calls it after each `send()`, so a cycle's 18 FEEDBACK frames reach it as one batch
    and no receiver thread is woken for them. `recv()` still returns what is left (frames the
    far side sends on its own clock, such as heartbeats)."""

    frames_answered: int = 0
    frames_read: int = 0

    @abstractmethod
    def take_answers(self) -> list:
        """Every frame queued for the host and not yet read, in order (counted as read)."""
