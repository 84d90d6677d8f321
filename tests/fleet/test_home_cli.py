"""``companion run --fleet FILE`` with a ``home_ned``: the member's map is moved into its own frame
(the map file is in the fleet's shared frame) — issue 18, third pass."""

import argparse
import json
import os
import shutil

import numpy as np

from companion.cli import run


def _prepare(tmp_path, fleet: dict, *extra: str):
    f = tmp_path / "fleet.yaml"
    f.write_text(json.dumps(fleet))
    parser = argparse.ArgumentParser()
    run.add_arguments(parser)
    args = parser.parse_args(["--fleet", str(f), "--log-dir", str(tmp_path / "log"), "--quiet", *extra])
    return run.prepare(args)


def test_a_member_with_a_home_plans_on_the_map_moved_into_its_frame(tmp_path):
    shared = _prepare(tmp_path, {"vehicle_id": 1})
    mine = _prepare(tmp_path, {"vehicle_id": 2, "home_ned": [10.0, -4.0, 0.0]})
    assert mine.fleet.home_ned == (10.0, -4.0, 0.0)
    pts = np.array([[0.0, 0.0], [5.0, 3.0], [-7.0, 2.0]])
    np.testing.assert_allclose(mine.umap.value(pts - [10.0, -4.0]), shared.umap.value(pts))
    b, c = shared.umap.bounds, mine.umap.bounds
    np.testing.assert_allclose(c, (b[0] - 10.0, b[1] - 10.0, b[2] + 4.0, b[3] + 4.0))


def test_a_reloaded_map_file_is_moved_into_the_members_frame_too(tmp_path):
    """The watched file is in the fleet's frame: the initial map is no update, and a real change
    arrives moved by the member's home as the first one was."""
    from companion.maps.io import load_map

    src = tmp_path / "shared.yaml"
    shutil.copy(run.builtin_path("maps", "six_near.yaml"), src)
    home = [10.0, -4.0, 0.0]
    prep = _prepare(tmp_path, {"vehicle_id": 2, "home_ned": home}, "--map", str(src))
    source, estimator = run.map_sources(prep)
    assert estimator is None and source is not None
    assert source.poll() is None  # the file it was read from is not an update
    changed = src.read_text().replace("mean: [-5.0, 6.0]", "mean: [-3.0, 6.0]")
    assert changed != src.read_text()
    tmp = tmp_path / "next.yaml"
    tmp.write_text(changed)
    os.replace(tmp, src)
    moved = source.poll()
    assert moved is not None
    shared = load_map(src)
    pts = np.array([[0.0, 0.0], [5.0, 3.0], [-7.0, 2.0], [12.0, -6.0]])
    np.testing.assert_allclose(moved.value(pts - np.array(home[:2])), shared.value(pts))
    assert source.poll() is None  # once per change


def test_altitude_per_peak_is_refused_in_a_fleet(tmp_path):
    """Each member keeps its altitude layer (the separation's second barrier): a per-peak
    altitude would move it out of its layer."""
    import pytest

    from companion.errors import InputError

    scenario = str(run.builtin_path("scenarios", "down_camera_per_peak.yaml"))
    parser = argparse.ArgumentParser()
    run.add_arguments(parser)
    alone = run.prepare(parser.parse_args(["--scenario", scenario, "--log-dir", str(tmp_path / "alone"), "--quiet"]))
    assert alone.config.sensor.altitude_per_peak  # one vehicle: allowed
    with pytest.raises(InputError, match="altitude_per_peak"):
        _prepare(tmp_path, {"vehicle_id": 2}, "--scenario", scenario)
