"""`companion plan`: its three outputs, and exit status 2 with one line on bad input."""

import csv

import numpy as np
import pytest

from companion.cli import main


def test_plan_writes_waypoints_score_and_figure(tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["plan", "--start", "9,-9", "--out", str(out), "--budget", "40", "--quiet"])
    assert rc == 0
    rows = list(csv.DictReader(open(out / "waypoints.csv")))
    assert list(rows[0]) == ["x", "y", "state"]
    assert (float(rows[0]["x"]), float(rows[0]["y"])) == (9.0, -9.0)
    assert {r["state"] for r in rows} <= {"GLOBAL", "LOCAL", "SPIRAL_FIT", "SPIRAL"}
    xy = np.array([[float(r["x"]), float(r["y"])] for r in rows])
    length = np.hypot(*np.diff(xy, axis=0).T).sum()
    assert 40.0 <= length < 42.0
    score = np.genfromtxt(out / "score.csv", delimiter=",", names=True)
    assert set(score.dtype.names) >= {"length_m", "waypoint_score", "path_score", "upper_bound"}
    assert np.all(np.diff(score["waypoint_score"]) >= -1e-12)
    assert np.all(score["waypoint_score"] <= score["upper_bound"] + 1e-9)
    assert 0 < score["waypoint_score"][-1] < 1
    png = (out / "plan.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert "waypoints" in capsys.readouterr().out


def test_plan_with_map_mode_and_config(tmp_path, configs_dir):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("planner:\n  mode: coverage\n  sensor_radius_m: 1.5\n")
    out = tmp_path / "o"
    rc = main(
        ["plan", "--map", str(configs_dir / "maps" / "test1_single.yaml"), "--start=-5,-5", "--out", str(out),
         "--budget", "30", "--config", str(cfg), "--mode", "thesis", "--quiet"]
    )
    assert rc == 0
    rows = list(csv.DictReader(open(out / "waypoints.csv")))
    assert any(r["state"] == "SPIRAL" for r in rows)


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--start", "1;2"], "--start"),
        (["--start", "a,b"], "--start"),
        (["--start", "50,0"], "outside the map bounds"),
        (["--map", "/nonexistent/map.yaml", "--start", "0,0"], "no such file"),
        (["--start", "0,0", "--budget", "-5"], "--budget"),
        (["--start", "0,0", "--config", "/nonexistent/c.yaml"], "c.yaml"),
    ],
)
def test_plan_bad_input_exits_2_with_one_line(tmp_path, capsys, args, needle):
    rc = main(["plan", "--out", str(tmp_path / "o"), *args])
    assert rc == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and needle in err


def test_plan_bad_map_file_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("type: gaussian_mixture\nbounds: [0, 1]\ncomponents: []\n")
    assert main(["plan", "--map", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
