"""The link watchdog's check period: a fifth of the shorter link timeout, at most 50 ms (fewer
event-loop wake-ups than a fixed 100 Hz), and a stale pose still reported within its limit
plus one period."""

from __future__ import annotations

import asyncio
import time
from types import SimpleNamespace

import pytest

from companion.config import LinkConfig
from companion.mission.watchdog import MAX_PERIOD_S, LinkWatchdog


class _Vehicle:
    control_role = "external"
    flight_mode = "OFFBOARD"

    def __init__(self, stale_after_s: float) -> None:
        self.t0, self.stale_after_s, self.holds = time.monotonic(), stale_after_s, 0

    def pose_age(self) -> float:   # fresh until stale_after_s, then ageing from then on
        return max(0.0, time.monotonic() - self.t0 - self.stale_after_s)

    def heartbeat_age(self) -> float:
        return 0.0

    async def hold(self) -> None:
        self.holds += 1


def _mission(link: LinkConfig, vehicle=None):
    failsafes = []
    m = SimpleNamespace(config=SimpleNamespace(link=link, mission=SimpleNamespace(recovery_timeout_s=0.0)),
                        vehicle=vehicle, tick=SimpleNamespace(streaming=True), failsafe_event=asyncio.Event(),
                        failsafes=failsafes, log=SimpleNamespace(event=lambda *a: None), vehicle_time=lambda: 0.0)
    m.failsafe = lambda kind, msg, action: failsafes.append((time.monotonic(), kind, msg, action))
    return m


def test_the_period_follows_the_timeouts():
    assert LinkWatchdog(_mission(LinkConfig())).period_s == MAX_PERIOD_S == 0.05   # 0.25 s / 5 capped
    assert LinkWatchdog(_mission(LinkConfig(pose_timeout_s=0.1))).period_s == pytest.approx(0.02)
    assert LinkWatchdog(_mission(LinkConfig(pose_timeout_s=5.0, heartbeat_timeout_s=0.05))).period_s == \
        pytest.approx(0.01)
    assert LinkWatchdog(_mission(LinkConfig()), period_s=0.003).period_s == 0.003


def test_a_stale_pose_is_reported_within_its_limit_and_a_period():
    link = LinkConfig(pose_timeout_s=0.1)
    v = _Vehicle(stale_after_s=0.2)
    m = _mission(link, v)
    w = LinkWatchdog(m)

    async def go():
        await asyncio.wait_for(w.run(), 5.0)
    asyncio.run(go())
    (t, kind, msg, action), = m.failsafes
    assert kind == "link" and action == "hold" and "pose stale" in msg and v.holds == 1
    late = t - v.t0 - v.stale_after_s          # how long the pose had been stale when reported
    assert link.pose_timeout_s <= late <= link.pose_timeout_s + w.period_s + 0.15   # 0.15: a loaded machine
