"""The first streaming tick (issue 13): ``ControlTick.start_streaming(pose)`` ticks a copy of the
follower on the current pose first, so the first answered pose does not pay first-call costs;
the setpoints sent are exactly those of a stream started cold."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from companion.config import FollowerConfig
from companion.follower import Follower
from companion.mavlink_io.pose import Pose
from companion.mission.tick import ControlTick

LEVEL = (1.0, 0.0, 0.0, 0.0)


class _Vehicle:
    armed, landed_state = True, "IN_AIR"

    def __init__(self) -> None:
        self.sent: list[tuple[tuple, float]] = []

    def send_attitude_target(self, q, thrust, time_s=None):
        self.sent.append((tuple(q), float(thrust)))
        return True


def _pose(t: float, k: int) -> Pose:
    return Pose(t, np.array((0.3 + 0.01 * k, -0.2, -1.0 + 0.005 * k)), np.array((0.1, 0.0, 0.0)), np.array(LEVEL), t, 0.0)


def _stream(warm: bool) -> list:
    vehicle = _Vehicle()
    tick = ControlTick(vehicle, converged_m=0.3, on_breach=lambda b: None, say_event=lambda kind, msg: None)
    tick.follower = Follower(FollowerConfig(), hover_thrust=0.49)
    for wp in ((0.0, 0.0, -1.0), (2.0, 1.0, -1.0), (4.0, -1.0, -1.2)):
        tick.follower.append_waypoint(wp)
    tick.start_streaming(_pose(9.98, 0) if warm else None)
    for k in range(40):
        tick.on_pose(_pose(10.0 + 0.02 * k, k))
    return vehicle.sent


def test_the_warm_up_changes_nothing_that_is_sent():
    cold, warm = _stream(False), _stream(True)
    assert len(warm) == 40 and warm == cold  # bit for bit: the dry ticks ran on a copy


def test_no_follower_no_warm_up():
    tick = ControlTick(_Vehicle(), converged_m=0.3, on_breach=lambda b: None, say_event=lambda kind, msg: None)
    tick.start_streaming(_pose(1.0, 0))  # nothing to warm: just streams
    assert tick.streaming


_FIRST = """
import json, sys
sys.path.insert(0, {here!r})
import numpy as np
from test_warm_up import _Vehicle, _pose
from companion.config import FollowerConfig
from companion.follower import Follower
from companion.mission.tick import ControlTick
rec = []
class R:
    def on_tick(self, r): rec.append(r.tick_us)
tick = ControlTick(_Vehicle(), converged_m=0.3, on_breach=lambda b: None, say_event=lambda k, m: None)
tick.observers.append(R())
tick.follower = Follower(FollowerConfig(), hover_thrust=0.49)
tick.follower.append_waypoint((0.0, 0.0, -1.0))
tick.start_streaming(_pose(9.98, 0) if sys.argv[1] == "warm" else None)
for k in range(60):
    tick.on_pose(_pose(10.0 + 0.02 * k, k))
print(json.dumps(rec))
"""


def _first_over_median(mode: str) -> float:
    """First tick's compute time over the median of ticks 3.. in a fresh interpreter."""
    code = _FIRST.format(here=str(Path(__file__).parent))
    out = subprocess.run([sys.executable, "-c", code, mode], capture_output=True, text=True, check=True).stdout
    us = json.loads(out)
    return us[0] / float(np.median(us[2:]))


def test_the_first_streaming_tick_costs_about_what_later_ones_do():
    """In a fresh interpreter (first calls are first there): the warmed first tick is of the
    order of the later ones (best of 3 processes, a loose bound for a noisy machine; cold it
    is 3-4.5x here)."""
    ratio = min(_first_over_median("warm") for _ in range(3))
    assert ratio <= 2.5, ratio
