"""Maps used in flight are spooled to disk, not kept in memory (issue 14: an estimator publishing
large grids grew the log by gigabytes an hour), and come back whole from map.npz."""

import gc
import weakref

import numpy as np

from companion.logs.flightlog import MAPS_SPOOL, FlightLog
from companion.logs.record import read_flight_log
from companion.maps import GaussianMixture, GridMap


def _grid(k: int) -> GridMap:
    v = np.full((50, 60), float(k + 1))
    return GridMap(v, (-2.0, -3.0), 0.1)


def test_the_log_holds_no_map_and_map_npz_has_every_one(tmp_path):
    log = FlightLog(tmp_path)
    refs = []
    for k in range(5):
        g = _grid(k)
        refs.append(weakref.ref(g))
        log.map_used(10.0 * k, g)
        del g
    gm = GaussianMixture.from_std([1.0], [[0.5, 0.5]], [[1.0, 2.0]], bounds=(-3, 3, -3, 3))
    log.map_used(60.0, gm)
    log.tick(t=0.0)
    log._rows.join()  # the writer thread spooled them
    gc.collect()
    assert all(r() is None for r in refs)  # nothing in the log keeps a map alive
    assert len(list((tmp_path / MAPS_SPOOL).glob("*.npz"))) == 6
    log.save({"scenario": "spool"})
    assert not (tmp_path / MAPS_SPOOL).exists()
    maps = read_flight_log(tmp_path).maps
    assert [t for t, _, _ in maps] == [0.0, 10.0, 20.0, 30.0, 40.0, 60.0]
    for k in range(5):
        assert np.all(maps[k][1].values == k + 1.0)
        assert maps[k][1].bounds == _grid(k).bounds
    assert np.allclose(maps[5][2], [[0.5, 0.5]])  # the mixture's means came along
    log.save({"scenario": "spool"})  # a second save keeps map.npz whole
    assert len(read_flight_log(tmp_path).maps) == 6
