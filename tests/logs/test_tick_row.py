"""``TickLog`` writes each tick as one row (``tick_row``): the same log as the named fields
(``tick(**fields)``), for random ticks, streaming and not, into ``ticks.npz`` and ``flight.mcap``'s rows."""

from __future__ import annotations

import numpy as np
import pytest

from companion.follower import FollowerCommand
from companion.logs.columns import ROW_WIDTH, STATE_CODES
from companion.logs.flightlog import FlightLog
from companion.logs.sinks import LogSinks
from companion.mavlink_io.pose import Pose
from companion.mission.observers import TickLog
from companion.mission.tick import TickRecord


def _named(log, r: TickRecord, state: str) -> None:
    """The tick as the named-field call writes it (the reference path)."""
    pose, cmd = r.pose, r.command
    if cmd is None:
        log.tick(t=pose.time_s, position=pose.position_ned, velocity=pose.velocity_ned, q=pose.q_wxyz,
                 airborne=1.0 if r.airborne else 0.0)
        return
    log.tick(t=pose.time_s, position=pose.position_ned, velocity=pose.velocity_ned, q=pose.q_wxyz,
             target_position=cmd.target_position, target_velocity=cmd.target_velocity,
             position_error=cmd.position_error, gamma=cmd.gamma, gamma_max=cmd.gamma_max,
             planner_state=STATE_CODES[state], u_des=cmd.u_des, rpy=(cmd.roll, cmd.pitch, cmd.yaw),
             thrust=r.thrust_sent, hover_thrust=cmd.hover_thrust, tick_us=r.tick_us, latency_us=r.latency_us,
             sent_wall_s=r.sent_wall_s, surveying=1.0 if r.surveying else 0.0, streaming=1.0, airborne=1.0)


def _random_tick(rng, k: int) -> TickRecord:
    u = lambda n: tuple(float(x) for x in rng.normal(size=n))
    q = rng.normal(size=4)
    pose = Pose(0.02 * k, rng.normal(size=3), rng.normal(size=3), q / np.linalg.norm(q), 0.02 * k, 5.0 + k)
    cmd = None
    if rng.random() < 0.7:
        cmd = FollowerCommand(tuple(q), float(rng.random()), *u(3), u(3), u(3), u(3), float(rng.random()),
                              float(rng.random() * 9), 9.0, False, float(rng.random()), False)
    return TickRecord(pose, cmd, float(rng.random()), float(rng.random() * 100), float(rng.random() * 900),
                      float(rng.random() * 1e4), bool(rng.random() < 0.5), bool(rng.random() < 0.5))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_tick_row_equals_named_fields(tmp_path, seed):
    rng = np.random.default_rng(seed)
    fast, ref = FlightLog(tmp_path / "fast", chunk_ticks=7), FlightLog(tmp_path / "ref", chunk_ticks=7)
    states = list(STATE_CODES)
    for k in range(60):
        r = _random_tick(rng, k)
        state = states[k % len(states)]
        TickLog(LogSinks(fast), lambda: state).on_tick(r)
        _named(ref, r, state)
    a, b = fast.columns(), ref.columns()
    assert len(a["t"]) == 60
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def test_tick_row_of_the_wrong_width_is_refused(tmp_path):
    log = FlightLog(tmp_path)
    with pytest.raises(ValueError, match=f"expected {ROW_WIDTH} numbers"):
        log.tick_row((0.0,) * (ROW_WIDTH - 1))
    log.tick_row((1.0,) * ROW_WIDTH)
    assert len(log) == 1
