"""Issue 14: Hypothesis-generated YAML documents and .npy files never crash the readers.

Whatever the bytes, ``load_map`` / ``load_config`` / ``load_yaml_text`` either return a valid
value or raise an ``InputError`` whose one-line message names the file; never another
exception, never a multi-line or huge message.
"""

from __future__ import annotations

import io
import re

import numpy as np
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from companion.config import load_config
from companion.errors import InputError
from companion.maps import GaussianMixture, GridMap, load_map
from mavwire.yamlsafe import load_yaml_text

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30), st.floats(allow_nan=True, allow_infinity=True),
                    st.text(max_size=12), st.sampled_from(["type", "gaussian_mixture", "grid", "bounds", "components"]))
keys = st.sampled_from(["type", "bounds", "components", "weight", "mean", "std", "cov", "file", "mission", "planner",
                        "link", "duration_s", "sensor_radius_m", "maps", "x"])
trees = st.recursive(scalars, lambda kids: st.one_of(st.lists(kids, max_size=5), st.dictionaries(keys, kids, max_size=5)),
                     max_leaves=30)
map_like = st.builds(lambda comps, bounds: {"type": "gaussian_mixture", "bounds": bounds, "components": comps},
                     st.lists(st.dictionaries(keys, trees, max_size=4), max_size=4),
                     st.one_of(trees, st.lists(st.floats(allow_nan=True), min_size=4, max_size=4)))
yaml_text = st.one_of(trees.map(yaml.safe_dump), map_like.map(yaml.safe_dump), st.text(max_size=200),
                      st.binary(max_size=200).map(lambda b: b.decode("latin-1")))


def _one_line(exc: InputError, name: str) -> None:
    line = str(exc)
    assert name in line and "\n" not in line and len(line) < 600, line


@SETTINGS
@given(text=yaml_text)
def test_generated_yaml_as_a_map(tmp_path, text):
    p = tmp_path / "gen.yaml"
    p.write_bytes(text.encode("utf-8", "replace"))
    try:
        m = load_map(p)
    except InputError as exc:
        _one_line(exc, "gen.yaml")
    else:
        assert isinstance(m, GaussianMixture) and np.isfinite(m.value(np.zeros(2)))


@SETTINGS
@given(text=st.one_of(trees.map(yaml.safe_dump), st.dictionaries(keys, trees, max_size=4).map(
    lambda d: yaml.safe_dump({"mission": d, "planner": d}))))
def test_generated_yaml_as_a_config(tmp_path, text):
    p = tmp_path / "gen_config.yaml"
    p.write_text(text, encoding="utf-8")
    try:
        load_config(p)
    except InputError as exc:
        _one_line(exc, "gen_config.yaml")


@SETTINGS
@given(text=yaml_text)
def test_the_bounded_loader_agrees_with_safe_load_on_ordinary_documents(text):
    try:
        ours = load_yaml_text(text, "doc.yaml")
    except InputError as exc:
        _one_line(exc, "doc.yaml")
        return
    try:
        theirs = yaml.safe_load(text)
    except Exception:  # noqa: BLE001 - safe_load refuses what we refuse with a message, or worse
        return
    if re.search(r"[0-9][eE][-+]?[0-9]", text):
        return  # 1e-3 is a number for us (YAML 1.2), a string for safe_load (YAML 1.1)
    assert repr(ours) == repr(theirs)  # repr: NaN != NaN


dtypes = st.sampled_from(["<f8", "<f4", "<i4", "|u1", "<c16", "|b1", "<U3", "|S2", "|O", "<f8,<i4", "<M8[s]", "|V4"])
shapes = st.lists(st.integers(0, 12), min_size=0, max_size=3).map(tuple)


def _npy_bytes(descr: str, shape: tuple, body: bytes) -> bytes:
    header = repr({"descr": descr if "," not in descr else [("a", "<f8"), ("b", "<i4")],
                   "fortran_order": False, "shape": shape}).encode()
    header += b" " * (63 - (len(header) + 10) % 64) + b"\n"
    return b"\x93NUMPY\x01\x00" + len(header).to_bytes(2, "little") + header + body


@SETTINGS
@given(descr=dtypes, shape=shapes, body=st.binary(max_size=2000), cut=st.integers(0, 200))
def test_generated_npy_grids(tmp_path, descr, shape, body, cut):
    data = _npy_bytes(descr, shape, body)
    data = data[: len(data) - cut] if cut < 100 else data
    p = tmp_path / "gen.npy"
    p.write_bytes(data)
    (tmp_path / "gen.yaml").write_text("bounds: [0, 11, 0, 11]\n")
    try:
        m = load_map(p)
    except InputError as exc:
        _one_line(exc, "gen.npy")
    else:
        assert isinstance(m, GridMap) and np.all(np.isfinite(m.values)) and m.values.sum() > 0


@SETTINGS
@given(values=st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=16, max_size=64))
def test_generated_npz_grids(tmp_path, values):
    n = int(np.sqrt(len(values)))
    buf = io.BytesIO()
    np.savez(buf, values=np.array(values[: n * n]).reshape(n, n), bounds=np.array([0.0, n - 1.0, 0.0, n - 1.0]))
    p = tmp_path / "gen.npz"
    p.write_bytes(buf.getvalue())
    try:
        m = load_map(p)
    except InputError as exc:
        _one_line(exc, "gen.npz")
    else:
        assert np.all(np.isfinite(m.values)) and np.all(m.values >= 0)
