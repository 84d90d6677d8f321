"""load_map: every format of DESIGN.md, and refusals that name the file and the problem."""

import numpy as np
import pytest

from companion.maps import GaussianMixture, GridMap, MapError, load_map


def test_builtin_maps_load(configs_dir):
    for name in ("test1_single", "five_far", "six_near", "default"):
        gm = load_map(configs_dir / "maps" / f"{name}.yaml")
        assert isinstance(gm, GaussianMixture)
    six = load_map(configs_dir / "maps" / "six_near.yaml")
    assert len(six) == 6
    near = [m for m in six.means if np.linalg.norm(m - [-5, 6]) < 1.5]
    assert len(near) == 2  # the two almost overlapping Gaussians of Fig. 2.2
    assert six.bounds == (-10.0, 10.0, -10.0, 10.0)


def test_yaml_mixture_with_std_and_cov(tmp_path):
    p = tmp_path / "m.yaml"
    p.write_text(
        "type: gaussian_mixture\nbounds: [-10, 10, -8, 8]\ncomponents:\n"
        "  - {weight: 0.5, mean: [3.0, -2.0], std: [1.0, 2.0]}\n"
        "  - {weight: 0.5, mean: [-4.0, 5.0], cov: [[2.0, 0.5], [0.5, 1.0]]}\n"
    )
    gm = load_map(p)
    np.testing.assert_allclose(gm.covariances[0], np.diag([1, 4]))
    np.testing.assert_allclose(gm.covariances[1], [[2, 0.5], [0.5, 1]])
    assert gm.bounds == (-10, 10, -8, 8)


def _grid_values():
    gm = GaussianMixture.from_std([1.0], [[0, 0]], [[1, 2]])
    return gm.discretize(0.5, (-5, 5, -4, 4)).values


def test_npz_npy_csv_and_yaml_grid_agree(tmp_path):
    v = _grid_values()
    bounds = [-5, 5, -4, 4]
    np.savez(tmp_path / "g.npz", values=v, bounds=np.array(bounds))
    np.save(tmp_path / "g.npy", v)
    (tmp_path / "g.yaml").write_text("type: grid\nfile: g.npy\nbounds: [-5, 5, -4, 4]\n")
    with open(tmp_path / "g.csv", "w") as f:
        f.write("# bounds: -5, 5, -4, 4\n")
        np.savetxt(f, v, delimiter=",")
    maps = [load_map(tmp_path / n) for n in ("g.npz", "g.npy", "g.yaml", "g.csv")]
    for m in maps:
        assert isinstance(m, GridMap)
        assert m.resolution == pytest.approx(0.5)
        assert m.bounds == pytest.approx((-5, 5, -4, 4))
        np.testing.assert_allclose(m.values, v, rtol=1e-12)


BAD_YAML = {
    "empty": ("", "empty"),
    "not yaml": ("type: [\n", "not valid YAML"),
    "list": ("- 1\n- 2\n", "expected a mapping"),
    "bad type": ("type: cloud\n", "'type' must be"),
    "no components": ("type: gaussian_mixture\ncomponents: []\n", "non-empty list"),
    "nan mean": ("type: gaussian_mixture\ncomponents:\n  - {weight: 1, mean: [.nan, 0], std: [1, 1]}\n", "NaN"),
    "negative weight": ("type: gaussian_mixture\ncomponents:\n  - {weight: -1, mean: [0, 0], std: [1, 1]}\n", "negative weight"),
    "zero mass": ("type: gaussian_mixture\ncomponents:\n  - {weight: 0, mean: [0, 0], std: [1, 1]}\n", "total weight is zero"),
    "not pd": ("type: gaussian_mixture\ncomponents:\n  - {weight: 1, mean: [0, 0], cov: [[1, 2], [2, 1]]}\n", "not positive definite"),
    "zero std": ("type: gaussian_mixture\ncomponents:\n  - {weight: 1, mean: [0, 0], std: [0, 1]}\n", "std must be positive"),
    "short mean": ("type: gaussian_mixture\ncomponents:\n  - {weight: 1, mean: [0], std: [1, 1]}\n", "list of 2 numbers"),
    "string weight": ("type: gaussian_mixture\ncomponents:\n  - {weight: a, mean: [0, 0], std: [1, 1]}\n", "weight must be a number"),
    "typo key": ("type: gaussian_mixture\ncomponents:\n  - {wieght: 1, mean: [0, 0], std: [1, 1]}\n", "unknown key 'wieght'"),
    "both std cov": ("type: gaussian_mixture\ncomponents:\n  - {weight: 1, mean: [0, 0], std: [1, 1], cov: [[1, 0], [0, 1]]}\n", "exactly one"),
    "empty bounds": ("type: gaussian_mixture\nbounds: [1, 1, 0, 2]\ncomponents:\n  - {weight: 1, mean: [0, 0], std: [1, 1]}\n", "empty"),
    "grid no file": ("type: grid\nbounds: [0, 1, 0, 1]\n", "needs 'file:'"),
}


@pytest.mark.parametrize("case", sorted(BAD_YAML))
def test_bad_yaml_maps_are_refused_with_the_file_name(tmp_path, case):
    text, message = BAD_YAML[case]
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(MapError) as info:
        load_map(p)
    assert str(p) in str(info.value)
    assert message in str(info.value)


def test_bad_grid_files(tmp_path):
    v = _grid_values()
    cases = []
    bad = v.copy()
    bad[3, 3] = np.nan
    np.savez(tmp_path / "nan.npz", values=bad, bounds=np.array([-5, 5, -4, 4]))
    cases.append(("nan.npz", "NaN"))
    np.savez(tmp_path / "neg.npz", values=-v, bounds=np.array([-5, 5, -4, 4]))
    cases.append(("neg.npz", "negative"))
    np.savez(tmp_path / "zero.npz", values=0 * v, bounds=np.array([-5, 5, -4, 4]))
    cases.append(("zero.npz", "total mass is zero"))
    np.savez(tmp_path / "shape.npz", values=v.ravel(), bounds=np.array([-5, 5, -4, 4]))
    cases.append(("shape.npz", "2-D"))
    np.savez(tmp_path / "nobounds.npz", values=v)
    cases.append(("nobounds.npz", "'bounds'"))
    np.savez(tmp_path / "rect.npz", values=v, bounds=np.array([-5, 5, -8, 8]))
    cases.append(("rect.npz", "not square"))
    (tmp_path / "trunc.npz").write_bytes(b"PK\x03\x04garbage")
    cases.append(("trunc.npz", "not a readable .npz"))
    np.save(tmp_path / "alone.npy", v)
    cases.append(("alone.npy", "beside it"))
    (tmp_path / "nohead.csv").write_text("1,2,3,4\n" * 4)
    cases.append(("nohead.csv", "# bounds"))
    (tmp_path / "text.csv").write_text("# bounds: 0, 3, 0, 3\na,b,c,d\n" * 4)
    cases.append(("text.csv", "not a CSV grid"))
    (tmp_path / "m.txt").write_text("x")
    cases.append(("m.txt", "unknown map format"))
    cases.append(("missing.yaml", "no such map file"))
    for name, message in cases:
        with pytest.raises(MapError) as info:
            load_map(tmp_path / name)
        assert name in str(info.value), name
        assert message in str(info.value), (name, str(info.value))
