"""How much of what one look can detect a point has had (issue 15): the coverage policies'
"seen" tests on a sensor whose looks compound (``looks: passes``). Pure numerics.

``CoverageField`` holds, with ``looks: passes``, the detection probability ``P`` of a point's
passes compounded; the policies test "mostly seen" as ``c >= 1/2`` (``CoveragePolicy``,
``RevisitPolicy``, ``peaks.Candidates``), a threshold made for the disc (``P = 1`` under it).
A camera whose best look detects ``p_peak = 0.54`` (a 40 m thermal survey) never reaches it
after one pass, so the policies would spiral again over ground just flown and jump to
candidates just seen. ``CoveragePolicy(seen="share")`` makes the tests read ``P / p_peak``
(``SeenShare``), the share of one best look (1 after one pass under the footprint's best
point, more after more passes); with ``looks: best`` (the disc among them) the field already
holds that share. Not the default: measured on the bench's maps it does not pay (README
"Sensor models"; on a weak gas sensor over one tall peak it stops the revisits that pay).
"""

from __future__ import annotations

import numpy as np

__all__ = ["SeenShare", "SEEN_MODES"]

SEEN_MODES = ("share", "absolute")


class SeenShare:
    """``field.evaluate`` as a share of one best look (module docstring), with the attributes
    ``peaks.Candidates`` keys its memo on (``segments_committed``, ``pending``)."""

    def __init__(self, field):
        self.field = field
        self.scale = float(field.peak) if field.looks is not None else 1.0

    @property
    def segments_committed(self) -> int:
        return self.field.segments_committed

    @property
    def pending(self) -> int:
        return self.field.pending

    def commit(self) -> None:
        self.field.commit()

    def evaluate(self, xy) -> np.ndarray:
        return np.asarray(self.field.evaluate(xy), dtype=float) / self.scale
