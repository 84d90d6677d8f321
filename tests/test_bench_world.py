"""`companion bench world`: its draws are seeded and valid, its judge flags a failed flight
(no flight here: the campaign is a benchmark, not a test)."""

import json

import numpy as np
import pytest

from companion.cli import main
from companion.config import load_config
from companion.maps import load_map
from sitl_stub.config import load_sim_config
from sitl_stub.model import hover_thrust
from testkit.bench.world import flight_figures, judge
from testkit.bench.world_draw import draw_flight, random_airframe, tuned

KS = range(24)


def _same(a, b):
    assert a.config == b.config and a.start == b.start and a.airframe == b.airframe
    assert a.update_times == b.update_times and a.wind == b.wind and a.invalid == b.invalid
    np.testing.assert_array_equal(a.umap.means, b.umap.means)


def test_a_draw_is_a_function_of_seed_and_flight_number():
    _same(draw_flight(3, 5), draw_flight(3, 5))  # --seed 3 --only 5 flies the same flight
    others = [draw_flight(3, k) for k in range(6)] + [draw_flight(4, 5)]
    assert len({json.dumps(d.config, sort_keys=True) + repr(d.start) for d in others}) == len(others)


def test_the_draws_cover_the_world():
    draws = [draw_flight(1, k) for k in range(60)]
    assert {"disc", "down", "forward", "range"} <= {d.sensor for d in draws}
    assert {"none", "random", "burst", "estimator"} <= {d.updates for d in draws}
    assert {"mixture", "edge", "flat"} <= {d.map_kind for d in draws}
    assert any(d.per_peak for d in draws) and any(d.load for d in draws) and any(d.gusts for d in draws)
    assert any(d.grid_res > 0 for d in draws) and any(not isinstance(d.airframe, str) for d in draws)
    assert any(d.invalid for d in draws) and sum(d.invalid is None for d in draws) >= 40
    assert max(len(d.umap.weights) for d in draws) > 30


def test_valid_draws_are_accepted_by_both_programs(tmp_path):
    valid = [d for d in (draw_flight(2, k) for k in KS) if d.invalid is None]
    assert len(valid) >= 16
    for draw in valid:
        comp, stub = draw.write(tmp_path / str(draw.k))
        cfg = load_config(tmp_path / str(draw.k) / "config.yaml")
        assert 0.3 <= cfg.follower.v_des <= 1.2 and 0.8 <= cfg.mission.altitude_m <= 2.5
        b = load_map(comp[1]).bounds
        assert b[0] <= draw.start[0] <= b[1] and b[2] <= draw.start[1] <= b[3]
        if "--vehicle" in stub:
            sim = load_sim_config(vehicle=stub[stub.index("--vehicle") + 1])
            assert 0.1 <= hover_thrust(sim.vehicle) <= 0.75


def test_random_airframes_are_within_px4s_range_and_tuned():
    rng = np.random.default_rng(5)
    frames = [random_airframe(rng) for _ in range(8)]
    for f in frames:
        assert 0.1 <= f["hover"] <= 0.75 and 0.3 <= f["vehicle"]["mass_kg"] <= 3.5
        assert 0.02 <= f["vehicle"]["motor_tau_s"] <= 0.10
    # the filter rejects a frame whose rate gains are too fast for its rotors (limit cycle)
    wild = dict(frames[0], control=dict(frames[0]["control"], roll_p=60.0, pitch_p=60.0,
                                        rate_p=[0.5, 0.5, 0.3]))
    wild["vehicle"] = dict(wild["vehicle"], motor_tau_s=0.1)
    assert all(tuned(f) for f in frames) and not tuned(wild)


def test_invalid_draws_are_refused_with_one_line(tmp_path, capsys):
    found = 0
    for k in range(200):
        draw = draw_flight(1, k)
        if draw.invalid is None:
            continue
        found += 1
        comp, _ = draw.write(tmp_path / str(k))
        code = main(["run", "--url", "udpout://127.0.0.1:9", "--log-dir", str(tmp_path / f"log{k}"), *comp])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1, (draw.invalid, err)
        assert "np.float64" not in err[0]
        if found == 6:
            break
    assert found == 6


def _log(tmp_path, z_offset=0.0, nan=False):
    n = 50
    target = np.zeros((n, 3))
    target[:, 2] = -1.0
    pos = target.copy()
    pos[10, 2] = -1.0 - z_offset
    if nan:
        pos[20, 0] = np.nan
    np.savez(tmp_path / "ticks.npz", position=pos, target_position=target, streaming=np.ones(n))
    (tmp_path / "report.json").write_text(json.dumps(
        {"verdict": "pass", "failsafes": [], "tracking_rmse_m": 0.01, "max_tracking_error_m": 0.05}))
    return flight_figures(tmp_path, 1.0)


def test_the_judge_passes_a_good_flight_and_flags_each_goal_missed(tmp_path):
    draw = draw_flight(2, next(k for k in KS if draw_flight(2, k).invalid is None))
    good = _log(tmp_path)
    assert good["climb"] == pytest.approx(0.0) and judge(draw, 0, "", good) == []
    high = _log(tmp_path, z_offset=0.5)
    assert high["climb"] == pytest.approx(0.5) and any("climb" in p for p in judge(draw, 0, "", high))
    assert any("NaN in ticks.position" in p for p in judge(draw, 0, "", _log(tmp_path, nan=True)))
    bad = dict(good, report=dict(good["report"], tracking_rmse_m=0.08, verdict="fail: 1 failsafe",
                                 failsafes=[{"kind": "failsafe"}]))
    problems = judge(draw, 1, "companion: failsafe\n", bad)
    assert any("rmse" in p for p in problems) and any("verdict" in p for p in problems)
    assert any("failsafe" in p for p in problems) and any(p.startswith("exit 1") for p in problems)
    assert judge(draw, 2, "companion: error: x\n", good)[0].startswith("refused a valid draw")
    assert judge(draw, 0, "", dict(good, report=None)) == ["no report.json"]


def test_the_judge_wants_an_invalid_draw_refused_in_one_line(tmp_path):
    draw = next(d for d in (draw_flight(1, k) for k in range(200)) if d.invalid is not None)
    assert judge(draw, 2, "companion: error: map.npz: NaN\n", {}) == []
    assert judge(draw, 0, "", _log(tmp_path))  # flown: not refused
    assert judge(draw, 2, "Traceback\n  File x\nValueError\n", {})  # not one line
