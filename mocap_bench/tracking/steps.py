"""Step consistency: the forward foot alternates at every step (issue 13).

In walking, one step is half a stride: the swing foot passes the stance foot and lands
ahead of it, so the foot that is ahead alternates from one step to the next.  A
tracker that loses the crossing -- the two legs overlap in the silhouette at mid-swing
and its legs "bounce" back instead of passing -- has the same foot ahead twice in a row:
a half-cycle slip, after which every leg angle belongs to the other leg.  The image
cannot tell the two labellings apart by the silhouette alone (mirroring the legs draws
the same outline), but the alternation can.

:class:`StepCheck` watches ``D = dir * (x_left_ankle - x_right_ankle) / H`` of the
estimate, the signed separation of the feet along the walking direction in body
heights.  An *apart* episode starts when ``|D|`` rises above ``apart`` and ends when
``|D|`` falls below ``together`` (hysteresis, so noise around one threshold does not cut
an episode in two).  Consecutive episodes must have opposite signs; one with the sign of
the one before is a slip, reported as soon as the feet are apart again (a few frames
after mid-swing, well within the step), so the tracker can mirror its legs at once.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class StepCheck:
    """The forward-foot alternation test, fed one separation per tracked frame."""

    apart: float = 0.15      # |D| (body heights) of feet clearly apart
    together: float = 0.05   # |D| of feet passing each other
    last_sign: int = 0       # sign of the last apart episode (0: none yet)
    inside: bool = False     # currently in an apart episode
    passed: bool = True      # the feet came together since the last episode
    steps: int = 0
    slips: int = 0

    def update(self, d: float) -> bool:
        """Feed this frame's separation; True when a slip is found (same foot ahead twice).

        After a slip the caller mirrors its legs; the episode then counts with the
        mirrored sign, so one slip is reported once.
        """
        if d != d:  # NaN: no estimate
            return False
        a = abs(d)
        if self.inside:
            if a < self.together:
                self.inside = False
                self.passed = True
            return False
        if a < self.together:
            self.passed = True
            return False
        if a < self.apart or not self.passed:
            return False
        sign = 1 if d > 0 else -1
        self.inside, self.passed = True, False
        self.steps += 1
        slip = self.last_sign == sign
        if slip:
            self.slips += 1
            sign = -sign  # the caller mirrors: this episode is the other foot's
        self.last_sign = sign
        return slip

    def mirrored(self) -> None:
        """The caller mirrored the legs for another reason: flip the remembered sign."""
        self.last_sign = -self.last_sign
