"""The MCAP flight log read back with the ``mcap`` reader: channels, schemas, counts, times."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from mcap.reader import make_reader

from companion.cli import main
from companion.errors import InputError
from companion.evaluation.report import build_report
from companion.logs.flightlog import FlightLog
from companion.logs.mcap import (FOOTPRINT_PERIOD_S, MCAP_NAME, PATH_PERIOD_S, RESIDUAL_PERIOD_S, SCORE_PERIOD_S,
                                 TF_PERIOD_S, TOPICS, McapLog)
from companion.logs.mcap_read import read_mcap_ticks
from companion.logs.record import read_flight_log
from companion.maps import GridMap

N, STREAM_FROM, DT = 600, 50, 0.02


class Both:
    """The mission's view: FlightLog and McapLog observe the same calls."""

    def __init__(self, d):
        self.logs = [FlightLog(d, chunk_ticks=128), McapLog(d, chunk_ticks=32)]

    def __getattr__(self, name):
        return lambda *a, **kw: [getattr(log, name)(*a, **kw) for log in self.logs]


def _fly(d):
    both = Both(d)
    both.map_used(0.0, GridMap(np.ones((21, 21)), (-5.0, -5.0), 0.5))
    both.event("phase", "take off", 0.0)
    for k in range(N):
        t = 1.0 + DT * k
        on = k >= STREAM_FROM
        fields = dict(t=t, position=(math.cos(t), math.sin(t), -1.0), velocity=(-math.sin(t), math.cos(t), 0.0),
                      q=(1.0, 0.0, 0.0, 0.0), airborne=1.0)
        if on:
            fields.update(target_position=(math.cos(t), math.sin(t), -1.0), position_error=0.01 + 0.001 * (k % 7),
                          rpy=(0.01, -0.02, 0.3), thrust=0.5, hover_thrust=0.49, streaming=1.0, surveying=1.0,
                          gamma=0.1 * k, gamma_max=0.1 * N + 1.0, sent_wall_s=50.0 + t)
        both.tick(**fields)
        if k % 100 == 0:
            both.waypoint((math.cos(t), math.sin(t), -1.0), "GLOBAL", t)
        if k == 300:
            both.map_used(t, GridMap(np.ones((21, 21)) * 2.0, (-5.0, -5.0), 0.5))
            both.event("failsafe", "altitude envelope left", t, action="hold")
    both.event("phase", "landed", 1.0 + DT * N)
    for log in both.logs:
        assert log.save({"outcome": {"landed": True, "disarmed": True}, "hover_source": "MPC_THR_HOVER"}) == []
    return both


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    d = tmp_path_factory.mktemp("mcap")
    _fly(d)
    return d


def _summary(path):
    with open(path, "rb") as f:
        s = make_reader(f).get_summary()
    counts = {c.topic: s.statistics.channel_message_counts.get(cid, 0) for cid, c in s.channels.items()}
    schemas = {c.topic: (s.schemas[c.schema_id].name, s.schemas[c.schema_id].encoding, c.message_encoding)
               for c in s.channels.values()}
    return s, counts, schemas


def test_every_channel_with_foxglove_schemas(flown):
    _s, counts, schemas = _summary(flown / MCAP_NAME)
    assert set(schemas) == set(TOPICS)
    for topic, (name, encoding, msg_encoding) in schemas.items():
        assert name == TOPICS[topic]
        if name.startswith("foxglove.") or topic in PROTOBUF_OURS:
            assert (encoding, msg_encoding) == ("protobuf", "protobuf"), topic
        else:
            assert (encoding, msg_encoding) == ("jsonschema", "json"), topic


PROTOBUF_OURS = ("/companion/tick", "/setpoint", "/tracking/error")  # companion.* schemas, FileDescriptorSets


def test_counts_and_time_range_match_ticks(flown):
    s, counts, _ = _summary(flown / MCAP_NAME)
    ticks = read_flight_log(flown).ticks
    streaming = int((ticks["streaming"] > 0.5).sum())
    assert counts["/vehicle/pose"] == len(ticks["t"]) == N
    # one batch per chunk of rows, or a part of one at a hand-over (3 events, 6 waypoints, 2 maps)
    assert math.ceil(N / 32) <= counts["/companion/tick"] <= math.ceil(N / 32) + 3 + 6 + 2
    assert counts["/setpoint"] == counts["/setpoint/attitude"] == counts["/tracking/error"] == streaming == N - STREAM_FROM
    assert counts["/planner/waypoints"] == 6 and counts["/map"] == 2
    assert counts["/events"] == 3 and counts["/failsafes"] == 1
    duration = ticks["t"][-1] - ticks["t"][0]
    assert abs(counts["/vehicle/path"] - duration / PATH_PERIOD_S) <= 2
    airborne = ticks["t"][ticks["airborne"] > 0.5]
    assert abs(counts["/sensor/footprint"] - (airborne[-1] - airborne[0]) / FOOTPRINT_PERIOD_S) <= 2
    assert abs(counts["/tf"] - duration / TF_PERIOD_S) <= 2
    assert counts["/planner/spline"] == 6 - 1  # a spline needs two waypoints (3 copies of the first + 1)
    survey = ticks["t"][ticks["surveying"] > 0.5]
    span = survey[-1] - survey[0]
    # score and residual: at most one per period of survey (one per chunk of rows handed over)
    assert span / (SCORE_PERIOD_S + 32 * DT) - 1 <= counts["/score"] <= span / SCORE_PERIOD_S + 1
    assert 1 <= counts["/map/residual"] <= span / RESIDUAL_PERIOD_S + 2
    # phase: one per phase event (2) and per change the ticks show (airborne, then survey)
    assert counts["/mission/phase"] == 2 + 2
    with open(flown / MCAP_NAME, "rb") as f:
        times = [m.log_time for _s, _c, m in make_reader(f).iter_messages(topics=["/vehicle/pose"])]
    np.testing.assert_array_equal(times, np.round(ticks["t"] * 1e9).astype(np.int64))  # one per tick, in order
    # the whole file spans the first map (t = 0) to the landing event, ticks inside
    assert s.statistics.message_start_time == 0
    assert s.statistics.message_end_time == round((1.0 + DT * N) * 1e9)


def test_tick_channel_reads_back_as_the_npz(flown):
    npz = read_flight_log(flown).ticks
    mc = read_mcap_ticks(flown / MCAP_NAME)
    for k in npz:
        np.testing.assert_allclose(mc[k], npz[k], rtol=0, atol=1e-12, err_msg=k)


def test_report_from_the_mcap_alone(flown, tmp_path):
    for name in ("flight.mcap", "events.json", "meta.json", "waypoints.csv", "map.npz"):
        (tmp_path / name).write_bytes((flown / name).read_bytes())
    from_npz = build_report(read_flight_log(flown))
    from_mcap = build_report(read_flight_log(tmp_path))
    assert from_mcap["tracking_rmse_m"] == pytest.approx(from_npz["tracking_rmse_m"], abs=1e-12)
    assert from_mcap["setpoint_gap"] == from_npz["setpoint_gap"]
    assert from_mcap["ticks"] == N and from_mcap["verdict"] == from_npz["verdict"]


def test_truncated_mcap_is_refused_with_one_line(flown, tmp_path, capsys):
    data = (flown / MCAP_NAME).read_bytes()
    (tmp_path / MCAP_NAME).write_bytes(data[: len(data) // 3])
    with pytest.raises(InputError, match="flight.mcap"):
        read_flight_log(tmp_path)
    assert main(["report", str(tmp_path), "--no-plots"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "flight.mcap" in err[0]


def test_unknown_tick_field_is_refused(tmp_path):
    log = McapLog(tmp_path)
    with pytest.raises(ValueError, match="unknown field 'speed'"):
        log.tick(t=0.0, speed=1.0)
    log.close()


def test_metadata_and_events_at_the_last_tick_time(flown, tmp_path):
    with open(flown / MCAP_NAME, "rb") as f:
        reader = make_reader(f)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert meta["companion"]["hover_source"] == "MPC_THR_HOVER"
    assert json.loads(meta["companion"]["json"])["outcome"]["landed"] is True
    log = McapLog(tmp_path)
    log.tick(t=3.5)
    rec = log.event("link", "pose late")  # no time given: the last tick's
    log.close()
    assert rec["t"] == 3.5
    with open(tmp_path / MCAP_NAME, "rb") as f:
        times = [m.log_time for _s, _c, m in make_reader(f).iter_messages(topics=["/events"])]
    assert times == [3_500_000_000]


def test_score_and_residual_follow_the_flown_survey(flown):
    """The live score is the covered share of the current map (resets with a new map, the
    total keeps the sum), the RMSE is the survey's since convergence."""
    with open(flown / MCAP_NAME, "rb") as f:
        msgs = [(c.topic, m) for _s, c, m in make_reader(f).iter_messages(topics=["/score", "/map/residual"],
                                                                           log_time_order=True)]
    scores = [json.loads(m.data) for t, m in msgs if t == "/score"]
    last_t = [m.log_time for t, m in msgs if t == "/score"][-1] / 1e9
    ticks = read_flight_log(flown).ticks
    err = ticks["position_error"][(ticks["surveying"] > 0.5) & (ticks["t"] <= last_t + 1e-9)]
    assert scores[-1]["rmse_m"] == pytest.approx(float(np.sqrt(np.mean(err**2))), rel=1e-9)
    totals = [s["score_total"] for s in scores]
    assert all(b >= a - 1e-12 for a, b in zip(totals, totals[1:]))  # never falls
    drops = [k for k in range(1, len(scores)) if scores[k]["score"] < scores[k - 1]["score"]]
    assert len(drops) == 1  # the second map (t = 7.0) starts a new union
    assert 0 < scores[-1]["score"] < scores[-1]["score_total"] <= 2.0


def test_map_and_residual_grids_decode_to_the_map_and_what_is_left_of_it(flown):
    """Foxglove's Grid as written: the map's raster (rows along east), and a residual that is
    never above the map's density and loses mass as the survey covers it."""
    from testkit.protobuf_wire import grid

    with open(flown / MCAP_NAME, "rb") as f:
        msgs = [(c.topic, grid(m.data)) for _s, c, m in make_reader(f).iter_messages(topics=["/map", "/map/residual"],
                                                                                      log_time_order=True)]
    maps = [g for t, g in msgs if t == "/map"]
    np.testing.assert_allclose(maps[0]["values"], np.ones((21, 21)), rtol=1e-6)
    np.testing.assert_allclose(maps[1]["values"], 2.0 * np.ones((21, 21)), rtol=1e-6)
    assert maps[0]["origin"] == (-5.0, -5.0) and maps[0]["cell"] == (0.5, 0.5) and maps[0]["frame_id"] == "ned"
    residual = [g for t, g in msgs if t == "/map/residual"]
    first_map = [g["values"].sum() for g in residual if g["values"].max() <= 1.0 + 1e-6]
    assert len(first_map) >= 2 and first_map[-1] < first_map[0]  # covered mass leaves the residual
    assert all(g["values"].min() >= 0.0 and g["values"].max() <= 2.0 + 1e-6 for g in residual)


def test_without_a_file_the_flight_so_far_is_still_kept(tmp_path):
    """``write_file=False`` (``--no-mcap`` with the status line): no file, the state only."""
    log = McapLog(tmp_path, write_file=False, chunk_ticks=16, sensor_radius_m=1.0, duration_s=10.0)
    log.map_used(0.0, GridMap(np.ones((21, 21)), (-5.0, -5.0), 0.5))
    for k in range(100):
        t = 1.0 + DT * k
        log.tick(t=t, position=(0.02 * k - 1.0, 0.0, -1.0), airborne=1.0, streaming=1.0, surveying=1.0,
                 position_error=0.02)
        if k % 25 == 0:
            log.waypoint((0.02 * k - 1.0, 0.0, -1.0), "GLOBAL", t)
    log.event("failsafe", "geofence left", 2.0)
    assert log.save() == []
    assert not (tmp_path / MCAP_NAME).exists()
    s = log.state()
    assert s.phase == "survey" and s.waypoints == 4 and s.maps == 1
    assert s.survey_time_s == pytest.approx(99 * DT) and s.survey_left_s == pytest.approx(10.0 - 99 * DT)
    assert s.rmse_m == pytest.approx(0.02) and s.error_m == pytest.approx(0.02)
    assert 0.0 < s.score <= 1.0 and s.failsafes == 1 and s.last_failsafe == "geofence left"


def test_the_spline_drawn_is_the_followers_path_over_its_last_segments():
    from companion.follower.bspline import StreamingBSpline
    from companion.logs.mcap import spline_points

    sp = StreamingBSpline()
    rng = np.random.default_rng(3)
    for _ in range(12):
        sp.append(tuple(rng.normal(size=3)))
    g = sp.gamma_max
    ref = np.array([sp.position(x) for x in np.linspace(0.0, g, int(g * 8) + 1)])
    np.testing.assert_allclose(spline_points(sp.control_points, 8, 100), ref, atol=1e-12)
    np.testing.assert_allclose(spline_points(sp.control_points, 8, 3), ref[-25:], atol=1e-12)  # 3 segments + end
    assert spline_points(sp.control_points[:3], 8, 10).shape == (0, 3)
