"""``Simulation.run_rows`` (the lockstep server's ground-truth rows without a pass each, issue
13) steps and samples exactly as one ``run_steps`` per row did."""

from __future__ import annotations

import math

from sitl_stub.autopilot import AttitudeSetpoint
from sitl_stub.config import SimConfig
from sitl_stub.inner_loop import quat_from_euler
from sitl_stub.sim import Simulation

PERIOD = 0.01  # the ground-truth log's 100 Hz


def _flying() -> Simulation:
    sim = Simulation(SimConfig())
    ap = sim.autopilot
    assert ap.arm(True, False, sim.time_s, sim.state) == 0
    ap.takeoff_alt_param = 2.0
    assert ap.takeoff(math.nan, sim.time_s, sim.state) == 0
    sim.run_steps(250)
    return sim


def _row(sim: Simulation) -> tuple:
    pos, vel, q, rates = sim.dyn.state()
    return (sim.time_s, tuple(pos), tuple(vel), tuple(q), tuple(rates))


def _per_row_passes(sim: Simulation, t_end: float, next_row: float, rows: list) -> float:
    """What the server's loop did before: one pass (``run_steps``) to each row."""
    while next_row < t_end - 1e-9:
        sim.run_steps(int(math.ceil((next_row - sim.time_s - 1e-9) / sim.dt)))
        rows.append(_row(sim))
        next_row += PERIOD
        if next_row <= sim.time_s:
            next_row = sim.time_s + PERIOD
    return next_row


def test_run_rows_matches_one_pass_per_row_with_setpoints_changing_between_messages():
    a, b = _flying(), _flying()
    rows_a: list = []
    rows_b: list = []
    next_a = next_b = math.ceil(a.time_s / PERIOD) * PERIOD + 0.003
    t = a.time_s
    for k in range(60):                 # 60 messages 20 ms apart, a new setpoint at each
        sp = AttitudeSetpoint(quat_from_euler(0.05 * math.sin(k / 5), 0.03, 0.0), None,
                              a.hover + 0.02 * math.cos(k / 7))
        for sim in (a, b):
            sim.autopilot.offer_setpoint(sp, sim.time_s)
        t += 0.02
        next_a = a.run_rows(t, next_a, PERIOD, lambda s: rows_a.append(_row(s)))
        next_b = _per_row_passes(b, t, next_b, rows_b)
        for sim in (a, b):
            n = int(math.ceil((t - sim.time_s - 1e-9) / sim.dt))
            if n > 0:
                sim.run_steps(n)
        assert a.time_s == b.time_s and next_a == next_b
    assert len(rows_a) >= 100 and rows_a == rows_b
    assert _row(a) == _row(b)


def test_run_rows_does_nothing_when_no_row_is_due_before_the_end():
    sim = _flying()
    t0 = sim.time_s
    rows: list = []
    assert sim.run_rows(t0 + 0.005, t0 + 0.01, PERIOD, rows.append) == t0 + 0.01
    assert rows == [] and sim.time_s == t0
