"""``companion run --fleet FILE`` with a ``home_ned``: the member's map is moved into its own frame
(the map file is in the fleet's shared frame) — issue 18, third pass."""

import argparse
import json

import numpy as np

from companion.cli import run


def _prepare(tmp_path, fleet: dict):
    f = tmp_path / "fleet.yaml"
    f.write_text(json.dumps(fleet))
    parser = argparse.ArgumentParser()
    run.add_arguments(parser)
    args = parser.parse_args(["--fleet", str(f), "--log-dir", str(tmp_path / "log"), "--quiet"])
    return run.prepare(args)


def test_a_member_with_a_home_plans_on_the_map_moved_into_its_frame(tmp_path):
    shared = _prepare(tmp_path, {"vehicle_id": 1})
    mine = _prepare(tmp_path, {"vehicle_id": 2, "home_ned": [10.0, -4.0, 0.0]})
    assert mine.fleet.home_ned == (10.0, -4.0, 0.0)
    pts = np.array([[0.0, 0.0], [5.0, 3.0], [-7.0, 2.0]])
    np.testing.assert_allclose(mine.umap.value(pts - [10.0, -4.0]), shared.umap.value(pts))
    b, c = shared.umap.bounds, mine.umap.bounds
    np.testing.assert_allclose(c, (b[0] - 10.0, b[1] - 10.0, b[2] + 4.0, b[3] + 4.0))
    assert mine.map_path is None and shared.map_path is not None  # a reload would be in the shared frame
