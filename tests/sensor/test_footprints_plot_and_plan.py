"""Issue 15: footprints.png, and `companion plan` with a sensor model."""

import math

import numpy as np
import pytest

from companion.cli import main
from companion.evaluation.footprints_plot import plot_footprints, pose_rows
from companion.maps import GaussianMixture
from companion.sensor import Camera, RangeSensor

GM = GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[2.0, 2.0]], bounds=(-5.0, 5.0, -5.0, 5.0))


def _poses(n=30, quaternion=True):
    t = np.linspace(0, 2 * math.pi, n)
    yaw = t + math.pi / 2
    pos = np.stack([3 * np.cos(t), 3 * np.sin(t), np.full(n, -1.5)], 1)
    if quaternion:
        q = np.stack([np.cos(yaw / 2), 0 * t, 0 * t, np.sin(yaw / 2)], 1)
        return np.hstack([pos, q])
    return np.hstack([pos, np.stack([0 * t, 0 * t, yaw], 1)])


def test_pose_rows_read_quaternions_and_angles_alike():
    a, ra, _ = pose_rows(_poses(quaternion=True))
    b, rb, _ = pose_rows(_poses(quaternion=False))
    assert np.allclose(a, b) and np.allclose(np.cos(ra[:, 2]), np.cos(rb[:, 2])) and np.allclose(np.sin(ra[:, 2]), np.sin(rb[:, 2]))
    with pytest.raises(ValueError):
        pose_rows(np.zeros((3, 5)))
    with pytest.raises(ValueError):
        pose_rows(np.full((3, 6), np.nan))


@pytest.mark.parametrize("sensor", [Camera(60, 45, 30.0, altitude_m=1.5), RangeSensor(0.5, 2.0, altitude_m=1.0), 1.0])
def test_plot_footprints_writes_a_png(tmp_path, sensor):
    out = plot_footprints(GM, _poses(), sensor, tmp_path / "footprints.png", plan_xy=_poses()[:, :2])
    png = out.read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_plan_with_a_camera_config_adds_the_model_score(tmp_path, capsys):
    cfg = tmp_path / "c.yaml"
    text = "sensor:\n  model: camera\n  mount_pitch_deg: 30\n  half_range_m: 3\n  altitude_m: 1.5\n"
    final = {}
    for looks in ("best", "passes"):
        cfg.write_text(text + f"  looks: {looks}\n")
        out = tmp_path / looks
        assert main(["plan", "--out", str(out), "--budget", "40", "--config", str(cfg), "--quiet"]) == 0
        score = np.genfromtxt(out / "score.csv", delimiter=",", names=True)
        assert "model_score" in score.dtype.names
        assert np.all(np.diff(score["model_score"]) >= -1e-12)
        final[looks] = score["model_score"][-1]
        if looks == "best":  # p < 1, one look per point counted: below the thesis disc (r = 1 m)
            assert 0 < final[looks] < score["path_score"][-1]
        assert "expected detected with Camera" in capsys.readouterr().out
    assert final["passes"] > final["best"]  # independent passes compound (the plan comes back)


def test_plan_refuses_a_blind_range_sensor(tmp_path, capsys):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("mission:\n  altitude_m: 5\nsensor:\n  model: range\n  range_max_altitude_m: 2\n")
    assert main(["plan", "--out", str(tmp_path / "o"), "--config", str(cfg), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "range_max_altitude_m" in err[0]
