"""Two companions and two stubs on this machine, a fleet over Zenoh across processes (issue 18)."""

import json

import pytest

from companion.cli.main import main as companion_main
from companion.fleet.member import load_fleet_file
from companion.scenario import builtin_path
from mavwire.typed_config import ConfigError
from testkit.fleet_launch import fly_fleet

pytestmark = pytest.mark.timeout(400)


def test_two_companions_two_stubs_fly_a_fleet_from_one_home_apart_in_every_phase(tmp_path):
    """One home for both (the stubs at one point): the take-off is sequenced (member 2 waits on
    the ground, unarmed, until member 1 has left its column) and every phase keeps the 2 m
    horizontally between airborne members, from the members' tlogs (sixth pass; this replaces
    the 25 s two-member flight of the same coverage)."""
    out = tmp_path / "fleet"
    run = fly_fleet(2, out, ["--scenario", str(builtin_path("scenarios", "default.yaml"))], start=(-9.0, 9.0),
                    bounds=(-10.0, 10.0, -10.0, 10.0), duration_s=20.0, speed=5.0, spread=0.0)
    assert run["exit"] == {1: 0, 2: 0}, [(d / "companion.out").read_text()[-2000:] for d in run["dirs"].values()]
    for k in (1, 2):
        fl = json.loads((out / f"vehicle-{k}" / "fleet.json").read_text())
        assert fl["peers"] == [3 - k]
        assert fl["messages_refused"] == 0 and fl["messages_received"] > 20
        assert fl["segments_merged"] > 5  # the other's coverage reached this planner
        assert fl["bytes_per_s"] < 5000
        assert fl["altitude_m"] == pytest.approx(1.0 + 2.0 * (k - 1))
    events = {k: json.loads((out / f"vehicle-{k}" / "events.json").read_text()) for k in (1, 2)}
    armed = {k: next(e["wall_time"] for e in ev if e["message"].startswith("arming")) for k, ev in events.items()}
    assert armed[1] < armed[2]  # by id
    assert any(e["message"].startswith("take-off waits on the ground: member 1") for e in events[2])
    assert companion_main(["report", str(out)]) == 0
    rep = json.loads((out / "fleet.json").read_text())
    fleet = rep["fleet"]
    assert fleet["members"] == 2 and fleet["all_pass"]
    assert fleet["airborne"]["separation_lost_samples"] == 0
    assert fleet["phases"]["airborne"]["min_horizontal_m"] >= 2.0, fleet["phases"]  # 0.00 m before: stacked
    for phase in ("takeoff", "transit", "survey"):
        assert fleet["phases"][phase]["min_horizontal_m"] >= 2.0, (phase, fleet["phases"])
    assert fleet["score"] > max(v["score"] for v in rep["vehicles"].values())
    assert (out / "fleet.png").is_file()


def test_the_fleet_file_is_validated(tmp_path):
    bad = tmp_path / "fleet.yaml"
    bad.write_text("vehicle_id: 2\nlisen: ['tcp/127.0.0.1:7447']\n")
    with pytest.raises(ConfigError, match="lisen"):
        load_fleet_file(bad)
    bad.write_text("vehicle_id: 0\n")
    with pytest.raises(ConfigError, match="vehicle_id"):
        load_fleet_file(bad)
    bad.write_text("fleet: {vehicle_id: 3, loss_timeout_s: -1}\n")
    with pytest.raises(ConfigError, match="loss_timeout_s"):
        load_fleet_file(bad)
    good = tmp_path / "ok.yaml"
    good.write_text("fleet: {vehicle_id: 3, connect: ['tcp/127.0.0.1:7447']}\n")
    cfg = load_fleet_file(good)
    assert cfg.vehicle_id == 3 and cfg.connect == ("tcp/127.0.0.1:7447",)


def test_run_refuses_a_bad_fleet_file_with_exit_2(tmp_path, capsys):
    bad = tmp_path / "fleet.yaml"
    bad.write_text("vehicle_id: 1\npublish_rate_hz: 0\n")
    code = companion_main(["run", "--url", "udpout://127.0.0.1:9", "--fleet", str(bad), "--log-dir", str(tmp_path / "log")])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "publish_rate_hz" in err[0] and str(bad) in err[0]


def test_demo_refuses_a_bad_fleet_size(capsys):
    assert companion_main(["demo", "--vehicles", "0"]) == 2
    assert "--vehicles" in capsys.readouterr().err


def test_run_with_an_endpoint_zenoh_cannot_open_exits_2_before_the_vehicle(tmp_path, capsys):
    bad = tmp_path / "fleet.yaml"
    bad.write_text("vehicle_id: 1\nlisten: ['tcp/999.0.0.1:1']\n")
    code = companion_main(["run", "--url", "udpout://127.0.0.1:9", "--fleet", str(bad), "--log-dir", str(tmp_path / "log"),
                           "--quiet"])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Zenoh session" in err[0] and "999.0.0.1" in err[0]


def test_a_companion_killed_mid_survey_is_lost_to_the_other_which_flies_on(tmp_path):
    out = tmp_path / "killed"
    run = fly_fleet(2, out, ["--scenario", str(builtin_path("scenarios", "default.yaml"))], start=(-9.0, 9.0),
                    bounds=(-10.0, 10.0, -10.0, 10.0), duration_s=30.0, speed=5.0, kill={2: 2.0})
    assert run["exit"][2] == -9  # SIGKILL
    assert run["exit"][1] == 0, (out / "vehicle-1" / "companion.out").read_text()[-2000:]
    fl = json.loads((out / "vehicle-1" / "fleet.json").read_text())
    kinds = [(e["kind"], e["vehicle_id"]) for e in fl["events"]]
    assert ("joined", 2) in kinds and ("lost", 2) in kinds
    lost_at = next(e["wall_s"] for e in fl["events"] if e["kind"] == "lost")
    joined_at = next(e["wall_s"] for e in fl["events"] if e["kind"] == "joined")
    assert lost_at > joined_at
    assert not (out / "vehicle-2" / "fleet.json").exists()  # killed: it wrote nothing more
