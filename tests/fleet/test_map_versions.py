"""A fleet's map version is the publisher's number when the file carries one (issue 18): members
reloading the one estimator's file agree on it even when one of them missed a publication."""

import numpy as np
import pytest

from companion.errors import InputError
from companion.fleet.frames import to_member_frame
from companion.fleet.node import next_map_version
from companion.maps.grid import GridMap
from companion.maps.io import load_map
from companion.maps.publish import grid_npz_bytes, write_atomically


def _grid(level: float = 1.0) -> GridMap:
    v = np.full((8, 8), level)
    v[3, 4] = 4.0 * level
    return GridMap(v, (-2.0, -3.0), 0.5)


def test_a_published_version_round_trips_through_the_npz_and_the_member_frame(tmp_path):
    path = tmp_path / "fleet_map.npz"
    write_atomically(path, grid_npz_bytes(_grid(), version=7))
    got = load_map(path)
    assert got.version == 7
    assert to_member_frame(got, (4.0, -1.0, 0.0)).version == 7
    write_atomically(path, grid_npz_bytes(_grid()))  # a file without one (a user's own map)
    assert load_map(path).version is None


def test_a_member_that_missed_a_publication_takes_the_publishers_number():
    current = 3
    skipped = _grid(2.0)
    skipped.version = 5  # the member missed version 4
    assert next_map_version(skipped, current) == 5
    plain = _grid()
    assert next_map_version(plain, current) == 4  # no number: the member counts
    stale = _grid()
    stale.version = 2  # a publisher restarted with lower numbers: never backwards
    assert next_map_version(stale, current) == 4
    assert next_map_version(plain, -1) == 0 and next_map_version(skipped, -1) == 5  # at start


@pytest.mark.parametrize("bad", [np.float64(3.0), np.array([1, 2]), np.int64(-1), np.arange(2000)])
def test_a_malformed_version_is_refused_at_the_edge(tmp_path, bad):
    import io

    buf = io.BytesIO()
    g = _grid()
    np.savez(buf, values=g.values, bounds=np.array(g.bounds), version=bad)
    path = tmp_path / "bad.npz"
    path.write_bytes(buf.getvalue())
    with pytest.raises(InputError, match="version"):
        load_map(path)
