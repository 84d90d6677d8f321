"""The stub's fast paths fly and log exactly what their reference forms do (issue 13).

- ``rate_loop.run_rate_loop`` (the fused physics-rate loop) against
  ``run_rate_loop_reference`` (one controller call per step): bit-identical state over a
  takeoff, attitude steps that saturate the mixer, direct body rates and a landing;
- ``GroundTruthLog`` (raw MuJoCo values in chunks, NED/FRD at the end) against rows built
  from ``Dynamics.state`` at each append.
"""

import math

import numpy as np
import pytest

from mavwire.frames import quat_from_euler
from sitl_stub.autopilot import AttitudeSetpoint, Mode
from sitl_stub.config import SimConfig, load_sim_config
from sitl_stub.groundtruth import COLUMNS, GroundTruthLog
from sitl_stub.sim import Simulation
from sitl_stub.streams import StreamSchedule


def _fly(sim: Simulation, rows=None) -> list:
    """Takeoff, offboard attitude/rate setpoints (some saturating), hold, land; the states."""
    ap = sim.autopilot
    ap.arm(True, False, sim.time_s, sim.state)
    ap.takeoff_alt_param = 2.0
    ap.takeoff(math.nan, sim.time_s, sim.state)
    states = []

    def run(n):
        for _ in range(n):
            sim.run_steps(7)          # not a multiple of the position-loop divider
            states.append((sim.dyn.data.qpos.tolist(), sim.dyn.data.qvel.tolist(),
                           list(sim.rate.integral), list(sim.motor_cmd)))
            if rows is not None:
                rows(sim)
    run(400)
    for i in range(300):
        roll = math.radians(40.0 if (i // 50) % 2 else -35.0)
        thrust = 0.95 if i % 90 < 10 else sim.hover / math.cos(roll)
        ap.offer_setpoint(AttitudeSetpoint(quat_from_euler(roll, 0.1, 0.3), None, thrust),
                          sim.time_s)
        if i == 5:
            ap.set_mode(Mode.OFFBOARD, sim.time_s, sim.state)
        run(1)
    for _ in range(100):
        ap.offer_setpoint(AttitudeSetpoint(None, (0.5, -0.4, 1.0), sim.hover), sim.time_s)
        run(1)
    ap.set_mode(Mode.LAND, sim.time_s, sim.state)
    run(1500)
    return states


@pytest.mark.parametrize("airframe", [None, "x500"])
def test_the_fused_rate_loop_flies_bit_for_bit_like_the_reference(airframe):
    cfg = load_sim_config(airframe=airframe) if airframe else SimConfig()
    fused, ref = Simulation(cfg), Simulation(cfg)
    ref.reference_rate_loop = True
    a, b = _fly(fused), _fly(ref)
    assert len(a) == len(b) > 2000
    assert a == b
    assert fused.autopilot.landed and ref.autopilot.landed
    # the flight did leave the ground and saturate: the comparison is not of a vehicle at rest
    qpos = np.array([s[0] for s in a])
    assert qpos[:, 2].max() > 1.5
    assert max(max(s[3]) for s in a) == 1.0


def test_the_airmode_mixer_path_is_the_reference_too():
    cfg = SimConfig()
    fused, ref = Simulation(cfg), Simulation(cfg)
    for sim in (fused, ref):
        sim.mixer.airmode = 1
    ref.reference_rate_loop = True
    assert _fly(fused) == _fly(ref)


def test_the_ground_truth_log_holds_the_state_of_each_append(tmp_path):
    sim = Simulation(SimConfig())
    log = GroundTruthLog(tmp_path / "gt.npz")
    expect = []

    def both(s):
        log.append(s)
        pos, vel, q, rates = s.dyn.state()
        ap = s.autopilot
        expect.append((s.time_s, *pos, *vel, *q, *rates, *s.dyn.motor_outputs(), s.thrust_sp,
                       float(ap.armed), float(Mode.custom_mode(ap.mode)), float(ap.landed)))
    _fly(sim, both)
    for _ in range(7000):         # past the first chunk of rows
        sim.run_steps(1)
        both(sim)
    got = log.array()
    assert got.shape == (len(expect), len(COLUMNS)) and len(log) == len(expect) > 8192
    assert np.array_equal(got, np.asarray(expect))
    path = log.save({"setpoints": 3})
    with np.load(path) as z:
        assert np.array_equal(z["d"], got[:, COLUMNS.index("d")])
        assert int(z["counters_setpoints"]) == 3


def test_an_empty_ground_truth_log_saves(tmp_path):
    log = GroundTruthLog(tmp_path / "gt.csv")
    assert log.array().shape == (0, len(COLUMNS))
    assert log.save().read_text().splitlines()[-1] == ",".join(COLUMNS)


class _ScanSchedule(StreamSchedule):
    """``StreamSchedule`` as it was: every call scans all the streams."""

    def next_time(self, horizon):
        t = horizon
        for name, _ in self._active:
            t = min(t, self.next_due[name])
        return t

    def due(self, t):
        out = []
        for name, interval in self._active:
            if self.next_due[name] > t + 1e-9:
                continue
            nxt = self.next_due[name] + interval
            self.next_due[name] = nxt if nxt > t else t + interval
            self.sent[name] += 1
            out.append(name)
        return out


def test_the_stream_schedule_keeps_its_earliest_due_time_right():
    rates = {"heartbeat": 1.0, "attitude": 20.0, "local_position_ned": 50.0, "odometry": 30.0,
             "gps_raw_int": 0.0, "system_time": 3.0}
    fast, scan = StreamSchedule(rates, ("local_position_ned",)), _ScanSchedule(rates)
    rng = np.random.default_rng(4)
    t = 0.0
    for i in range(20000):
        if i % 500 == 250:          # a client changes a rate (or switches a stream off / on)
            name = str(rng.choice(list(rates)))
            interval = float(rng.choice([0.0, 0.01, 0.033, 0.5]))
            fast.set_interval(name, interval, t)
            scan.set_interval(name, interval, t)
        horizon = t + 0.05
        assert fast.next_time(horizon) == scan.next_time(horizon)
        t = fast.next_time(horizon) if i % 3 else t + 0.004     # sometimes between events
        assert fast.due(t) == scan.due(t)
    assert fast.sent == scan.sent and sum(fast.sent.values()) > 15000
