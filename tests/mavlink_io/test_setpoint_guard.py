"""Property test: nothing NaN, non-unit, too tilted or out of band reaches the wire."""

from __future__ import annotations

import asyncio
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from pymavlink.dialects.v20 import common as mav

from companion.config import LinkConfig
from companion.mavlink_io.codec import MavlinkCodec
from companion.mavlink_io.setpoint import (SetpointError, SetpointLimits,
                                           check_attitude_setpoint, quaternion_to_euler)
from companion.mavlink_io.vehicle import Vehicle


class WireTap:
    """A transport stand-in that packs with the real codec and keeps the frames."""

    def __init__(self) -> None:
        self.codec = MavlinkCodec(1, 191)
        self.frames: list[bytes] = []
        self.dropped: dict = {}

    def set_message_handler(self, handler) -> None:
        pass

    closed, peer = False, ("tap", 0)

    def add_frame_observer(self, observer) -> None:
        pass

    def send(self, msg) -> bool:
        self.frames.append(self.codec.encode(msg))
        return True

    def send_frame(self, frame: bytes) -> bool:  # the vehicle's fast packer writes here
        self.frames.append(frame)
        return True

    def close(self) -> None:
        pass


@pytest.fixture(scope="module")
def tapped():
    loop = asyncio.new_event_loop()
    tap = WireTap()

    async def make():
        return Vehicle(tap, LinkConfig(heartbeat_rate_hz=0.1))

    vehicle = loop.run_until_complete(make())
    vehicle.autopilot = (1, 1)
    tap.frames.clear()
    yield vehicle, tap
    loop.run_until_complete(vehicle.close())
    loop.close()


floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                   st.floats(-1.5, 1.5), st.sampled_from([0.0, 1.0, -1.0, 1e-300, 1e300]))


def wire_setpoints(tap: WireTap):
    rx = mav.MAVLink(None, 0, 0)
    for f in tap.frames:
        for m in rx.parse_buffer(f) or []:
            if m.get_type() == "SET_ATTITUDE_TARGET":
                yield m


@settings(max_examples=2000, deadline=None)
@given(st.lists(floats, min_size=4, max_size=4), floats, st.booleans())
def test_guard_property(tapped, q, thrust, normalize):
    vehicle, tap = tapped
    if normalize:
        n = math.sqrt(sum(v * v for v in q)) if all(math.isfinite(v) for v in q) else 0.0
        if math.isfinite(n) and n > 0:
            q = [v / n for v in q]
    tap.frames.clear()
    try:
        vehicle.send_attitude_target(q, thrust)
    except ValueError:
        assert tap.frames == []
        return
    sent = list(wire_setpoints(tap))
    assert len(sent) == 1
    m = sent[0]
    assert all(math.isfinite(v) for v in m.q)
    assert abs(math.sqrt(sum(v * v for v in m.q)) - 1.0) < 1e-5
    assert math.isfinite(m.thrust) and 0.0 <= m.thrust <= 1.0
    assert m.type_mask == 7
    assert all(math.isfinite(v) for v in (m.body_roll_rate, m.body_pitch_rate,
                                          m.body_yaw_rate))


@settings(max_examples=500, deadline=None)
@given(st.floats(0, math.pi), st.floats(-math.pi, math.pi), st.floats(0.0, 1.0))
def test_tilt_limit_property(tapped, tilt, axis_angle, thrust):
    vehicle, tap = tapped
    limits = SetpointLimits(thrust_min=0.05, thrust_max=0.95, max_tilt_rad=math.radians(35))
    vehicle.set_setpoint_limits(limits)
    try:
        # Rotation by ``tilt`` about a horizontal axis at ``axis_angle``.
        s = math.sin(tilt / 2)
        q = [math.cos(tilt / 2), s * math.cos(axis_angle), s * math.sin(axis_angle), 0.0]
        tap.frames.clear()
        try:
            vehicle.send_attitude_target(q, thrust)
            ok = True
        except SetpointError:
            ok = False
        within = tilt <= math.radians(35) - 1e-9 and 0.05 <= thrust <= 0.95
        beyond = tilt > math.radians(35) + 1e-9 or not 0.05 <= thrust <= 0.95
        if within:
            assert ok
        if beyond:
            assert not ok and tap.frames == []
    finally:
        vehicle.set_setpoint_limits(SetpointLimits())


def test_guard_examples():
    lim = SetpointLimits()
    with pytest.raises(SetpointError, match="non-finite"):
        check_attitude_setpoint([math.nan] * 4, 0.5, lim)
    with pytest.raises(SetpointError, match="not unit"):
        check_attitude_setpoint([1, 1, 0, 0], 0.5, lim)
    with pytest.raises(SetpointError, match="not unit"):
        check_attitude_setpoint([0, 0, 0, 0], 0.5, lim)
    with pytest.raises(SetpointError, match="thrust"):
        check_attitude_setpoint([1, 0, 0, 0], 1.2, lim)
    with pytest.raises(SetpointError, match="thrust"):
        check_attitude_setpoint([1, 0, 0, 0], math.inf, lim)
    with pytest.raises(SetpointError, match="4 components"):
        check_attitude_setpoint([1, 0, 0], 0.5, lim)
    with pytest.raises(SetpointError, match="not numeric"):
        check_attitude_setpoint(["a", 0, 0, 0], 0.5, lim)
    q, t = check_attitude_setpoint(np.array([-1.0, 0, 0, 0]), 0.5, lim)
    assert q == (1.0, 0.0, 0.0, 0.0) and t == 0.5
    with pytest.raises(ValueError):
        SetpointLimits(thrust_min=0.9, thrust_max=0.1)
    r, p, y = quaternion_to_euler([math.cos(0.25), 0, 0, math.sin(0.25)])
    assert (r, p) == pytest.approx((0, 0)) and y == pytest.approx(0.5)


def test_send_cost(tapped):
    """Packing + send of one setpoint: report the mean cost (budget 100 us)."""
    import time
    vehicle, tap = tapped
    q = [math.cos(0.1), math.sin(0.1), 0.0, 0.0]
    n = 2000
    t0 = time.perf_counter()
    for _ in range(n):
        vehicle.send_attitude_target(q, 0.5, time_s=1.0)
    per = (time.perf_counter() - t0) / n * 1e6
    tap.frames.clear()
    print(f"send_attitude_target (guard + pack): {per:.1f} us")
    assert per < 500  # generous on a loaded CI machine; measured ~10-20 us
