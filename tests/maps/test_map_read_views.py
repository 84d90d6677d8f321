"""Grid files read without copies (issue 13: the 5000^2 map): the same values as numpy's own
reader, a corrupted stored member refused by its CRC, and grid queries unchanged at the edges."""

from __future__ import annotations

import io

import numpy as np
import pytest

from companion.errors import MapError
from companion.maps.grid import GridMap
from companion.maps.io import parse_map
from companion.maps.limits import MapLimits
from companion.maps.readers import parse_npy, parse_npz


def _npz_bytes(values, bounds=(-3.0, 3.0, -3.0, 3.0), compressed=False) -> bytes:
    buf = io.BytesIO()
    (np.savez_compressed if compressed else np.savez)(buf, values=values, bounds=np.array(bounds))
    return buf.getvalue()


@pytest.mark.parametrize("order", ["C", "F"])
@pytest.mark.parametrize("dtype", ["<f8", ">f8", "<f4", "<i4"])
def test_npy_view_equals_numpy_load(order, dtype):
    rng = np.random.default_rng(3)
    arr = np.asarray(rng.uniform(0, 9, size=(7, 5)), dtype=dtype, order=order)
    buf = io.BytesIO()
    np.save(buf, arr)
    data = buf.getvalue()
    got = parse_npy(data, "x.npy", MapLimits())
    np.testing.assert_array_equal(got, np.load(io.BytesIO(data)))
    assert got.dtype == np.load(io.BytesIO(data)).dtype


@pytest.mark.parametrize("compressed", [False, True])
def test_npz_values_equal_and_stored_ones_are_views(compressed):
    values = np.random.default_rng(4).uniform(0, 1, size=(9, 9))
    data = _npz_bytes(values, compressed=compressed)
    got, bounds = parse_npz(data, "m.npz", MapLimits())
    np.testing.assert_array_equal(got, values)
    np.testing.assert_array_equal(bounds, [-3.0, 3.0, -3.0, 3.0])
    assert not got.flags.writeable   # a read-only view (of the file's bytes when stored)
    base = got.base
    while isinstance(base, np.ndarray):
        base = base.base
    assert (getattr(base, "obj", None) is data) == (not compressed)


def test_corrupted_stored_member_is_refused():
    values = np.full((6, 6), 0.5)
    data = bytearray(_npz_bytes(values))
    at = bytes(data).index(np.float64(0.5).tobytes())   # a byte of the values, not the header
    data[at] ^= 0x01
    with pytest.raises(MapError, match="m.npz: not a readable .npz archive"):
        parse_npz(bytes(data), "m.npz", MapLimits())


def test_grid_on_a_file_view_is_read_only_and_queries_as_a_copy():
    rng = np.random.default_rng(5)
    values = rng.uniform(0, 1, size=(12, 10))
    umap = parse_map(_npz_bytes(values, bounds=(0.0, 11.0, 0.0, 9.0)), "g.npz")
    copy = GridMap(values.copy(), (0.0, 0.0), 1.0)
    assert not umap.values.flags.writeable
    pts = np.column_stack([rng.uniform(-2, 13, 200), rng.uniform(-2, 11, 200)])   # edges and beyond
    for name in ("value", "gradient", "hessian", "second_differences"):
        np.testing.assert_allclose(getattr(umap, name)(pts), getattr(copy, name)(pts), rtol=0, atol=0)


def test_grid_edge_stencil_repeats_border_cells():
    """Eq. 2.28 at the border: the pseudo-gradient uses the edge cell repeated (as np.pad 'edge')."""
    values = np.arange(16.0).reshape(4, 4) + 1.0
    g = GridMap(values, (0.0, 0.0), 1.0)
    padded = np.pad(values, 1, mode="edge")
    # at node (0, 0) the central difference along north is (v[1,0] - v[-1 -> 0, 0]) / 2
    expect_n = (padded[2, 1] - padded[0, 1]) / 2.0
    expect_e = (padded[1, 2] - padded[1, 0]) / 2.0
    np.testing.assert_allclose(g.gradient(np.array([[0.0, 0.0]]))[0], [expect_n, expect_e])
