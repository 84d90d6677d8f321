"""Issue 12 item 4: `companion map-publish` writes maps atomically where `run --map` watches."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from companion.cli import main
from companion.cli.map_publish import TlogPositions
from companion.maps import FileMapSource, GridMap, load_map
from companion.maps.publish import write_atomically

MAP_A = """type: gaussian_mixture
bounds: [-10, 10, -10, 10]
components:
  - {weight: 0.5, mean: [3.0, -2.0], std: [1.0, 2.0]}
  - {weight: 0.5, mean: [-4.0, 5.0], std: [2.0, 1.0]}
"""
MAP_B = MAP_A.replace("[3.0, -2.0]", "[1.0, 1.0]")
PRIOR = """type: gaussian_mixture
bounds: [-5, 5, -5, 5]
components:
  - {weight: 1.0, mean: [0.0, 0.0], std: [3.0, 3.0]}
"""


def test_publish_validates_and_the_watcher_sees_one_update_per_change(tmp_path, capsys):
    a, b, watched = tmp_path / "a.yaml", tmp_path / "b.yaml", tmp_path / "live.yaml"
    a.write_text(MAP_A)
    b.write_text(MAP_B)
    assert main(["map-publish", str(a), "--to", str(watched)]) == 0
    src = FileMapSource(watched, initial=load_map(watched))
    assert src.poll() is None
    assert main(["map-publish", str(a), "--to", str(watched)]) == 0  # same content again
    assert src.poll() is None
    assert main(["map-publish", str(b), "--to", str(watched)]) == 0
    new = src.poll()
    assert new is not None and np.allclose(new.means[0], [1.0, 1.0]) and src.poll() is None and src.reloads == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.yaml", "b.yaml", "live.yaml"]  # no temp files left


def test_a_bad_map_is_refused_and_the_watched_file_is_untouched(tmp_path, capsys):
    good, bad, watched = tmp_path / "good.yaml", tmp_path / "bad.yaml", tmp_path / "live.yaml"
    good.write_text(MAP_A)
    bad.write_text(MAP_A.replace("weight: 0.5", "weight: .nan", 1))
    assert main(["map-publish", str(good), "--to", str(watched)]) == 0
    before = watched.read_bytes()
    capsys.readouterr()
    assert main(["map-publish", str(bad), "--to", str(watched)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "bad.yaml" in err[0] and "NaN" in err[0]
    assert watched.read_bytes() == before
    assert main(["map-publish", str(good), "--to", str(tmp_path / "live.npy")]) == 2  # bounds would live elsewhere


def test_a_mixture_is_published_as_a_grid(tmp_path, capsys):
    a, watched = tmp_path / "a.yaml", tmp_path / "live.npz"
    a.write_text(MAP_A)
    assert main(["map-publish", str(a), "--to", str(watched), "--resolution", "0.5"]) == 0
    grid = load_map(watched)
    assert isinstance(grid, GridMap) and grid.resolution == pytest.approx(0.5)
    assert grid.value(np.array([3.0, -2.0])) == pytest.approx(load_map(a).value(np.array([3.0, -2.0])), rel=1e-6)


def test_alternating_publications_are_each_seen_once_and_never_partial(tmp_path):
    watched = tmp_path / "live.yaml"
    write_atomically(watched, MAP_A.encode())
    src = FileMapSource(watched, initial=load_map(watched))
    for k in range(20):
        write_atomically(watched, (MAP_B if k % 2 == 0 else MAP_A).encode())
        assert src.poll() is not None and src.last_error is None
    assert src.reloads == 20 and src.refusals == 0


def _tlog(path, points, partial_tail=True):
    from pymavlink.dialects.v20 import common

    mav = common.MAVLink(None, srcSystem=1, srcComponent=1)
    with open(path, "wb") as f:
        for k, (t, x, y) in enumerate(points):
            frame = mav.local_position_ned_encode(int(t * 1000), x, y, -1.5, 0.7, 0.0, 0.0).pack(mav)
            f.write(struct.pack(">Q", 1_700_000_000_000_000 + k * 20_000) + frame)
            hb = mav.heartbeat_encode(2, 12, 0, 0, 4).pack(mav)  # other traffic is skipped
            f.write(struct.pack(">Q", 1_700_000_000_000_000 + k * 20_000) + hb)
        if partial_tail:
            f.write(struct.pack(">Q", 0) + b"\xfd\x1c")  # a record cut short: left for the next read


def test_tlog_positions_follow_a_growing_log(tmp_path):
    path = tmp_path / "flight.tlog"
    pts = [(0.02 * k, 0.01 * k, -0.02 * k) for k in range(100)]
    _tlog(path, pts)
    reader = TlogPositions(path)
    got = reader.read()
    assert len(got) == 100 and got[10] == pytest.approx(pts[10], abs=1e-5)
    assert reader.read() == []


def test_the_estimator_process_publishes_what_was_flown(tmp_path, capsys):
    prior, log_dir, watched = tmp_path / "prior.yaml", tmp_path / "log", tmp_path / "live.npz"
    prior.write_text(PRIOR)
    log_dir.mkdir()
    pts = [(0.02 * k, 0.0, -4.0 + 8.0 * k / 399) for k in range(400)]  # 8 s along east, north = 0
    _tlog(log_dir / "flight.tlog", pts)
    code = main(["map-publish", "--estimator", "--from", str(prior), "--to", str(watched), "--flight-log", str(log_dir),
                 "--period", "2", "--regrow", "1e9", "--idle-exit", "0.3", "--quiet"])
    assert code == 0
    grid = load_map(watched)
    assert isinstance(grid, GridMap)
    h0 = load_map(prior)
    on, off = np.array([[0.0, 0.0], [0.0, 2.0]]), np.array([[4.0, 0.0], [-4.0, 3.0]])
    assert np.all(grid.value(on) < 0.3 * h0.value(on))
    assert np.allclose(grid.value(off), h0.value(off), rtol=0.05)


def test_the_estimator_refuses_bad_arguments(tmp_path, capsys):
    prior = tmp_path / "prior.yaml"
    prior.write_text(PRIOR)
    for argv, text in ((["--to", str(tmp_path / "x.yaml")], "npz"), (["--to", str(tmp_path / "x.npz"), "--period", "0"], "--period"),
                       (["--to", str(tmp_path / "x.npz"), "--p-detect", "2"], "p_detect")):
        capsys.readouterr()
        assert main(["map-publish", "--estimator", "--from", str(prior), "--flight-log", str(tmp_path)] + argv) == 2
        err = capsys.readouterr().err.splitlines()
        assert len(err) == 1 and text in err[0], err


def test_the_estimator_writes_each_map_georeferenced_too(tmp_path, capsys):
    """Issue 19: with --home the estimator's maps are also GeoTIFFs (WGS84) beside --to, placed
    so that reading one back at the same home gives the map it published."""
    import rasterio

    from companion.geo import Home, load_georeferenced

    prior, log_dir, watched = tmp_path / "prior.yaml", tmp_path / "log", tmp_path / "live.npz"
    prior.write_text(PRIOR)
    log_dir.mkdir()
    _tlog(log_dir / "flight.tlog", [(0.02 * k, 0.0, -4.0 + 8.0 * k / 399) for k in range(400)])
    code = main(["map-publish", "--estimator", "--from", str(prior), "--to", str(watched), "--flight-log", str(log_dir),
                 "--period", "2", "--regrow", "1e9", "--idle-exit", "0.3", "--quiet", "--home", "41.8167,2.9833,120"])
    assert code == 0
    tif = watched.with_suffix(".tif")
    with rasterio.open(tif) as ds:
        assert ds.crs.to_epsg() == 4326
    grid = load_map(watched)
    back, _ = load_georeferenced(tif, Home(41.8167, 2.9833, 120.0), earth="px4_sphere")
    pts = np.array([[0.0, 0.0], [0.0, 2.0], [3.0, -3.0], [-2.0, 1.0]])  # flown (taken out) and not
    np.testing.assert_allclose(back.value(pts), grid.value(pts), rtol=0.05, atol=0.02 * grid.values.max())
    assert not list(tmp_path.glob(".*.tmp"))
    capsys.readouterr()
    assert main(["map-publish", "--estimator", "--from", str(prior), "--flight-log", str(log_dir), "--to",
                 str(tmp_path / "x.npz"), "--home", "91,0"]) == 2
    assert "--home" in capsys.readouterr().err
