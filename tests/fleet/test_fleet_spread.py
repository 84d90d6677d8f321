"""Issue 18: a spread launch (each stub its own home, each member the matching home_ned) with one
estimator for the fleet (`map-publish --estimator`, every member's log), as `companion demo
--vehicles N --spread M --estimator` flies it."""

import json
import math

import numpy as np
import pytest

from companion.cli.main import main as companion_main
from companion.cli.demo import _fleet_estimator
from companion.fleet.report import write_fleet_report
from companion.logs.record import read_flight_log
from companion.maps import load_map
from companion.scenario import builtin_path, load_scenario
from testkit.fleet_launch import fly_fleet, spread_homes

pytestmark = pytest.mark.timeout(400)
EARTH_R = 6371000.0  # the stub's spherical earth


def _home_position(tlog):
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(str(tlog))
    m = conn.recv_match(type="HOME_POSITION")
    return m.latitude * 1e-7, m.longitude * 1e-7


def test_spread_homes_are_centred_and_zero_is_one_home():
    assert spread_homes(3, 4.0)[:, 1].tolist() == [-4.0, 0.0, 4.0]
    assert not np.any(spread_homes(2, 0.0))


def test_a_spread_fleet_with_one_estimator_flies_in_one_shared_frame(tmp_path):
    scenario = builtin_path("scenarios", "default.yaml")
    sc = load_scenario(scenario)
    out = tmp_path / "fleet"
    source, estimator = _fleet_estimator(scenario, sc, out)
    run = fly_fleet(2, out, source, start=(-9.0, 9.0), bounds=sc.umap.bounds, duration_s=25.0, speed=5.0, spread=4.0,
                    estimator=estimator)
    logs = [(d / "companion.out").read_text()[-2000:] for d in run["dirs"].values()]
    assert run["exit"] == {1: 0, 2: 0} and run["estimator"] == 0, logs
    # the homes: 4 m apart along east, in the fleet files and in the stubs' geodetic homes
    homes = {k: np.array(json.loads((d / "fleet.yaml").read_text())["home_ned"]) for k, d in run["dirs"].items()}
    assert homes[1].tolist() == [0.0, -2.0, 0.0] and homes[2].tolist() == [0.0, 2.0, 0.0]
    (lat1, lon1), (lat2, lon2) = (_home_position(d / "flight.tlog") for d in run["dirs"].values())
    d_north = math.radians(lat2 - lat1) * EARTH_R
    d_east = math.radians(lon2 - lon1) * EARTH_R * math.cos(math.radians(lat1))
    assert d_north == pytest.approx(0.0, abs=0.05) and d_east == pytest.approx(4.0, abs=0.05)
    # each vehicle took off at its own local origin: 4 m apart in the shared frame
    recs = {k: read_flight_log(d) for k, d in run["dirs"].items()}
    first = {k: np.asarray(r.ticks["position"][0][:2]) for k, r in recs.items()}
    for k in (1, 2):
        assert np.hypot(*first[k]) < 0.3, first[k]
    # the positions they exchanged (shared frame, measured live by each member) agree with the logs
    # moved into the shared frame by the fleet report
    rep = write_fleet_report(out, recompute=False, plots=False)
    sep_logs = rep["fleet"]["phases"]["airborne"]["min_horizontal_m"]  # both airborne, from the tlogs
    for k, d in run["dirs"].items():
        fl = json.loads((d / "fleet.json").read_text())
        assert fl["min_horizontal_separation_m"] == pytest.approx(sep_logs, abs=0.5), (k, fl, rep["fleet"])
        assert fl["segments_merged"] > 10 and fl["messages_refused"] == 0
    assert rep["fleet"]["airborne"]["separation_lost_samples"] == 0 and rep["fleet"]["all_pass"]
    # the one estimator: several maps, each member reloading them, and the last map lower on
    # both members' paths (in the shared frame) than the prior
    est_lines = (out / "estimator.out").read_text().splitlines()
    published = sum("estimated map" in line for line in est_lines)
    assert published >= 3, est_lines
    for k, d in run["dirs"].items():
        reloads = (d / "companion.out").read_text().count("[map] new map received")
        assert 2 <= reloads <= published, (k, reloads, published)
    prior, final = load_map(out / "prior.npz"), load_map(out / "fleet_map.npz")
    for k, r in recs.items():
        surv = r.ticks["surveying"] > 0.5
        path = r.ticks["position"][surv][:, :2] + homes[k][:2]
        mid = path[len(path) // 3: 2 * len(path) // 3]
        ratio = final.value(mid) / np.maximum(prior.value(mid), 1e-12)
        assert np.median(ratio) < 0.7, (k, np.median(ratio))
    assert companion_main(["report", str(out)]) == 0


def test_demo_refuses_a_bad_spread_and_run_points_a_fleet_estimator_at_map_publish(tmp_path, capsys):
    assert companion_main(["demo", "--vehicles", "2", "--spread", "nan"]) == 2
    assert "--spread" in capsys.readouterr().err
    fleet = tmp_path / "fleet.yaml"
    fleet.write_text("vehicle_id: 1\n")
    code = companion_main(["run", "--url", "udpout://127.0.0.1:9", "--fleet", str(fleet), "--estimator",
                           "--log-dir", str(tmp_path / "log")])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "map-publish --estimator" in err[0] and "--flight-log" in err[0]


def test_the_stub_home_offset_moves_the_geodetic_home_and_bad_offsets_exit_2(capsys):
    from sitl_stub.cli import main as stub_main
    from sitl_stub.config import SimConfig, offset_home

    base = SimConfig().autopilot
    moved = offset_home(SimConfig(), 10.0, -20.0).autopilot
    assert math.radians(moved.home_lat_deg - base.home_lat_deg) * EARTH_R == pytest.approx(10.0, rel=1e-9)
    assert math.radians(moved.home_lon_deg - base.home_lon_deg) * EARTH_R * math.cos(math.radians(base.home_lat_deg)) \
        == pytest.approx(-20.0, rel=1e-9)
    for bad in ("1", "x,2", "nan,0", "0,1e6"):
        capsys.readouterr()
        with pytest.raises(SystemExit) as exc:
            stub_main(["--home-offset", bad, "--duration", "1"])
        assert exc.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "--home-offset" in err[0], err
