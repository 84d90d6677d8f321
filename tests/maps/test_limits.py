"""Issue 14, the map part: every map read is bounded and every map is numerically safe."""

from __future__ import annotations

import io
import os
import zipfile

import numpy as np
import pytest

from companion.config import ConfigError, load_config
from companion.errors import InputError
from companion.maps import MapError, MapLimits, load_map
from mavwire.yamlsafe import YamlLimits, load_yaml_text

LAUGHS = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{c}: &{c} [{', '.join(['*' + p] * 10)}]\n" for p, c in zip("abcdefgh", "bcdefghi")
)


def _mixture(components: str, bounds="[-10, 10, -10, 10]") -> str:
    return f"type: gaussian_mixture\nbounds: {bounds}\ncomponents:\n{components}"


# -- the bounded YAML loader ----------------------------------------------------------------
@pytest.mark.parametrize("text, message", [
    (LAUGHS, "expands to more than"),
    ("[" * 5000 + "]" * 5000, "nested deeper than 64"),
    ("a:\n" + "".join(" " * (2 * i) + f"k{i}:\n" for i in range(1, 200)) + " " * 400 + "v: 1\n", "nested deeper"),
    ("a: &a [1]\nb: [" + ", ".join(["*a"] * 101) + "]\n", "more than 100 aliases"),
    ("a: &a [*a]\n", "recursive alias"),
    ("x: " + "9" * 100_000 + "\n", "not valid YAML"),
    ("!!python/object:os.system {}", "is not allowed"),
    ("a: !!python/name:os.system", "not valid YAML"),
    ("a: 1\n---\nb: 2\n", "2 documents"),
    ("{{{ not yaml", "not valid YAML"),
])
def test_bounded_yaml_refuses_hostile_documents(text, message):
    with pytest.raises(InputError) as info:
        load_yaml_text(text, "f.yaml")
    line = str(info.value)
    assert line.startswith("f.yaml: ") and message in line and "\n" not in line and len(line) < 300


def test_bounded_yaml_keeps_ordinary_anchors_and_its_limits_are_configurable():
    doc = load_yaml_text("base: &b {v: 1}\nother: {<<: *b, w: 2}\n", "c.yaml")
    assert doc == {"base": {"v": 1}, "other": {"v": 1, "w": 2}}
    with pytest.raises(InputError, match="nested deeper than 3"):
        load_yaml_text("a: {b: {c: {d: 1}}}", "c.yaml", YamlLimits(max_depth=3))


# -- file types and sizes --------------------------------------------------------------------
def test_special_files_are_refused(tmp_path):
    fifo = tmp_path / "m.yaml"
    os.mkfifo(fifo)
    with pytest.raises(MapError, match="FIFO"):
        load_map(fifo)
    folder = tmp_path / "d.yaml"
    folder.mkdir()
    with pytest.raises(MapError, match="folder"):
        load_map(folder)
    loop = tmp_path / "loop.yaml"
    loop.symlink_to(loop)
    with pytest.raises(MapError, match="loop.yaml"):
        load_map(loop)
    big = tmp_path / "big.npz"
    with open(big, "wb") as f:
        f.truncate(300 * 1024 * 1024)
    with pytest.raises(MapError, match="more than the"):
        load_map(big)


def test_component_and_cell_limits_are_configurable(tmp_path):
    p = tmp_path / "m.yaml"
    p.write_text(_mixture("".join(f"  - {{weight: 1, mean: [{i % 10}, 0], std: [1, 1]}}\n" for i in range(12))))
    assert len(load_map(p)) == 12
    with pytest.raises(MapError, match="12 components is more than the 10 allowed"):
        load_map(p, MapLimits(max_components=10))
    g = tmp_path / "g.npz"
    np.savez(g, values=np.ones((30, 30)), bounds=np.array([0.0, 29.0, 0.0, 29.0]))
    assert load_map(g).shape == (30, 30)
    with pytest.raises(MapError, match="more than"):
        load_map(g, MapLimits(max_grid_cells=100))


# -- arrays that are not real numbers --------------------------------------------------------
def _npz(path, **arrays):
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    path.write_bytes(buf.getvalue())


@pytest.mark.parametrize("values, message", [
    (np.ones((8, 8)) * (1 + 1j), "complex"),
    (np.array([["a"] * 8] * 8), "strings"),
    (np.ones((8, 8), dtype=bool), "booleans"),
    (np.zeros((8, 8), dtype=[("a", float), ("b", float)]), "structured"),
])
def test_npy_and_npz_of_non_numbers_are_refused(tmp_path, values, message):
    npy = tmp_path / "g.npy"
    np.save(npy, values)
    (tmp_path / "g.yaml").write_text("bounds: [0, 7, 0, 7]\n")
    with pytest.raises(MapError, match=message):
        load_map(npy)
    npz = tmp_path / "g.npz"
    _npz(npz, values=values, bounds=np.array([0.0, 7.0, 0.0, 7.0]))
    with pytest.raises(MapError, match=message):
        load_map(npz)


def test_npz_with_string_bounds_or_a_bomb_is_refused(tmp_path):
    p = tmp_path / "s.npz"
    _npz(p, values=np.ones((8, 8)), bounds=np.array(["0", "7", "0", "7"]))
    with pytest.raises(MapError, match="strings"):
        load_map(p)
    bomb = tmp_path / "bomb.npz"
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("values.npy", b"\0" * (450 * 1024 * 1024))
    assert bomb.stat().st_size < 2_000_000
    with pytest.raises(MapError, match="more than allowed"):
        load_map(bomb)


# -- maps that would evaluate to NaN or infinity, or hold no mass -----------------------------
@pytest.mark.parametrize("components, bounds, message", [
    ("  - {weight: 1e308, mean: [0, 0], std: [1, 1]}\n  - {weight: 1e308, mean: [1, 0], std: [1, 1]}\n", None, "overflow"),
    ("  - {weight: 1, mean: [0, 0], std: [1e-160, 1]}\n", None, "degenerate"),
    ("  - {weight: 1, mean: [0, 0], std: [1e-80, 1]}\n", None, "degenerate"),
    ("  - {weight: 1, mean: [0, 0], cov: [[1, 1], [1, 1]]}\n", None, "not positive definite"),
    ("  - {weight: 1, mean: [0, 0], cov: [[1, 0.99999999999999], [0.99999999999999, 1]]}\n", None, "degenerate"),
    ("  - {weight: 1, mean: [500, 500], std: [1, 1]}\n", None, "no mass inside"),
    ("  - {weight: 1e300, mean: [0, 0], std: [1e-3, 1e-3]}\n", None, "overflow"),
    ("  - {weight: 1, mean: [0, 0], std: [1, 1]}\n", "[-1e300, 1e300, -1e300, 1e300]", "degenerate"),
])
def test_numerically_unsafe_mixtures_are_refused(tmp_path, components, bounds, message):
    p = tmp_path / "m.yaml"
    p.write_text(_mixture(components, bounds or "[-10, 10, -10, 10]"))
    with pytest.raises(MapError) as info:
        load_map(p)
    assert str(p) in str(info.value) and message in str(info.value)


def test_grids_that_overflow_are_refused(tmp_path):
    p = tmp_path / "g.npz"
    _npz(p, values=np.full((8, 8), 1e308), bounds=np.array([0.0, 7.0, 0.0, 7.0]))
    with pytest.raises(MapError, match="too large"):
        load_map(p)
    c = tmp_path / "g.csv"
    c.write_text("# bounds: 0, 3, 0, 3\n" + "1,2,inf,4\n" * 4)
    with pytest.raises(MapError, match="NaN or infinity"):
        load_map(c)


# -- config values that would fail in the air ------------------------------------------------
@pytest.mark.parametrize("text, key", [
    ("mission: {duration_s: 0}", "mission.duration_s"),
    ("mission: {duration_s: 1.0e12}", "mission.duration_s"),
    ("planner: {sensor_radius_m: 0}", "planner.sensor_radius_m"),
    ("planner: {sensor_radius_m: 1.0e9}", "planner.sensor_radius_m"),
    ("link: {pose_timeout_s: 0}", "link.pose_timeout_s"),
    ("link: {heartbeat_timeout_s: 0}", "link.heartbeat_timeout_s"),
    ("follower: {v_des: 0}", "follower.v_des"),
    ("vehicle: {mass_kg: 0}", "vehicle.mass_kg"),
    ("maps: {max_components: 0}", "maps.max_components"),
    ("maps: {parse_timeout_s: 0}", "maps.parse_timeout_s"),
    ("mission: {duration_s: " + "[1, " * 30 + "]" * 30 + "}", "mission.duration_s"),
])
def test_config_values_that_fail_in_flight_are_refused_naming_the_key(tmp_path, text, key):
    p = tmp_path / "c.yaml"
    p.write_text(text + "\n")
    with pytest.raises(ConfigError) as info:
        load_config(p)
    line = str(info.value)
    assert str(p) in line and key in line and len(line) < 300


def test_config_maps_section_sets_the_limits(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("maps: {max_components: 50, parse_timeout_s: 1.5}\n")
    cfg = load_config(p)
    assert cfg.maps == MapLimits(max_components=50, parse_timeout_s=1.5)
