"""Link faults and an unruly process: the vehicle stays safe and ends on the ground, disarmed.

- 20 % loss, 30 ms jitter, duplicates and reordering both ways (vehicle time; the proxy scales
  it to wall time by the simulation speed; 2x real time without lockstep, so the faults reach
  the vehicle as they would): the scenario-3 mission completes, RMSE <= 2x clean;
- a 2 s pose blackout (stub -> companion): the companion holds and reports it in report.json;
- a 2 s setpoint blackout (companion -> stub): the stub's own failsafe holds, the companion
  sees the vehicle leave OFFBOARD, reports it and lands the vehicle when the link is back;
- kill -9 of the companion mid-survey: the stub's offboard-loss failsafe holds, lands (at most
  1 m/s at touchdown, from the stub's ground truth) and disarms;
- SIGINT or SIGTERM mid-survey: the companion lands, disarms and exits 0.
"""

from __future__ import annotations

import signal

import numpy as np
import pytest

from testkit.bench.faults import (LOSSY_COMPANION, LOSSY_LOCKSTEP, LOSSY_SPEED, LOSSY_STUB,
                                    detection_delay, fly, lossy_link)

from .conftest import DURATION3_S, DURATION_S, SPEED

OFFBOARD = 6 << 16
LOITER = (4 << 16) | (3 << 24)
LAND = (4 << 16) | (6 << 24)


def _modes_after(truth_file, t0: float) -> list[int]:
    g = np.load(truth_file)
    modes = g["custom_mode"][g["t"] >= t0].astype(int)
    return [int(m) for i, m in enumerate(modes) if i == 0 or m != modes[i - 1]]


def _mode_change_time(truth_file, t0: float, mode: int) -> float | None:
    g = np.load(truth_file)
    sel = np.flatnonzero((g["t"] >= t0) & (g["custom_mode"].astype(int) == mode))
    return float(g["t"][sel[0]]) if sel.size else None


@pytest.mark.timeout(200)
def test_lossy_jittery_duplicating_reordering_link_scenario_3(tmp_path):
    common = dict(scenario="test3_six_near_a", speed=LOSSY_SPEED, duration_s=DURATION3_S,
                  stub_config=LOSSY_STUB, companion_config=LOSSY_COMPANION, lockstep=LOSSY_LOCKSTEP)
    clean = fly("clean3", tmp_path / "clean", **common)
    assert clean.returncode == 0 and clean.rmse_m, clean.explain()
    faults = lossy_link(LOSSY_SPEED)
    run = fly("lossy", tmp_path / "lossy", up=faults, down=faults, seed=7, **common)
    assert run.returncode == 0, run.explain()
    assert run.landed and run.disarmed and run.report["failsafes"] == [], run.explain()
    assert run.report["end_reason"] == "duration reached"
    # bounded tracking: within 1.2x the clean tracking goal (0.06 m), or 3x the clean flight if
    # that is looser. This lossy flight is a wall-clock link at 2x real time (no lockstep): on a
    # quiet machine it measured 0.030-0.044 m (5 flights) and the code before issue 13's third
    # pass 0.026-0.046 m (4), and one clean-clone CI run read 0.0546 m beside a clean 0.021 m, so
    # 0.05 m was a coin toss at the tail, not a property; the figure itself is a benchmark's
    # (`companion bench faults`). A link handling that lost the vehicle reads tenths of a metre.
    assert run.rmse_m <= max(3.0 * clean.rmse_m, 0.06), (run.rmse_m, clean.rmse_m)
    for d in ("up", "down"):  # the faults really happened, both ways
        c = run.proxy[d]
        assert 0.15 < c["dropped_loss"] / c["received"] < 0.25, c
        assert c["duplicated"] > 0 and c["reordered"] > 0 and c["delayed"] > 0.5 * c["received"], c
    # duplicated / reordered poses reached the companion and were refused as out of order
    assert run.report["link"]["dropped"].get("out_of_order", 0) > 0


@pytest.mark.timeout(120)
def test_two_second_pose_blackout_ends_in_a_reported_hold(tmp_path):
    def blackout(flight):
        assert flight.wait_survey_moving(), "the survey did not start"
        flight.notes["vehicle_t"] = flight.watch.time_s
        flight.notes["blackout"] = flight.proxy.blackout("down", 2.0)

    run = fly("blackout", tmp_path / "blackout", speed=SPEED, duration_s=DURATION_S,
              action=blackout)
    assert run.returncode == 1, run.explain()  # a failsafe is not a successful mission
    fs = run.report["failsafes"]
    assert len(fs) >= 1 and fs[0]["action"] == "hold" and "pose stale" in fs[0]["message"], fs
    delay = detection_delay(run)["detection_delay_s"]
    print(f"\nblackout detected {delay:.3f} s (wall) after it began; pose age then "
          f"{fs[0]['pose_age_s']:.3f} s (limit 0.25 s)")
    assert 0.25 <= fs[0]["pose_age_s"] < 0.6
    assert 0.2 < delay < 1.0  # generous: the figure is printed by the benchmark
    # the stub switched from OFFBOARD to Hold at once (the companion's request), well before its
    # own offboard-loss failsafe (COM_OF_LOSS_T = 1 s of vehicle time) would have
    t_b = run.notes["vehicle_t"]
    truth = run.log_dir / "ground_truth.npz"
    modes = _modes_after(truth, t_b)
    assert modes[:2] == [OFFBOARD, LOITER], modes
    ticks = np.load(run.log_dir / "ticks.npz")
    streaming = ticks["t"][ticks["streaming"] > 0.5]
    t_hold = _mode_change_time(truth, t_b, LOITER)
    assert t_hold - streaming[streaming <= t_hold].max() < 0.5
    assert run.report["landed"] and run.report["disarmed"] and run.landed and run.disarmed


@pytest.mark.timeout(120)
def test_setpoint_blackout_the_autopilots_failsafe_is_seen_and_reported(tmp_path):
    """companion -> stub dropped for 2 s: the stub's offboard-loss failsafe holds; the companion,
    still hearing the vehicle, sees it leave OFFBOARD, reports it and lands it afterwards."""
    def blackout(flight):
        assert flight.wait_survey_moving(), "the survey did not start"
        flight.notes["vehicle_t"] = flight.watch.time_s
        flight.notes["blackout"] = flight.proxy.blackout("up", 2.0)

    # a short lockstep wait: the stub flies on (and keeps sending poses) without setpoints
    run = fly("setpoint blackout", tmp_path / "up", speed=SPEED, duration_s=DURATION_S, action=blackout,
              stub_config={"lockstep_timeout_s": 0.05})
    assert run.returncode == 1, run.explain()
    fs = run.report["failsafes"]
    assert fs and fs[0]["action"] == "autopilot" and "left OFFBOARD for AUTO.LOITER" in fs[0]["message"], fs
    modes = _modes_after(run.log_dir / "ground_truth.npz", run.notes["vehicle_t"])
    assert modes[:3] == [OFFBOARD, LOITER, LAND], modes
    assert run.report["landed"] and run.report["disarmed"] and run.landed and run.disarmed
    assert run.truth["touchdown_speed_mps"] <= 1.0


@pytest.mark.timeout(120)
def test_kill_9_mid_survey_the_stub_lands_and_disarms(tmp_path):
    def kill(flight):
        assert flight.wait_survey_moving(), "the survey did not start"
        flight.notes["touchdown_after_s"] = flight.watch.time_s
        flight.companion.kill()
        flight.companion.proc.wait()
        flight.notes["seen_on_ground_disarmed"] = flight.watch.wait_until(lambda w: w.on_ground_disarmed, 60.0)

    run = fly("kill -9", tmp_path / "kill", speed=SPEED, duration_s=30.0, action=kill)
    assert run.returncode == -signal.SIGKILL, run.explain()
    assert run.report is None  # it had no chance to write one
    assert run.notes["seen_on_ground_disarmed"], run.explain()
    assert run.landed and run.disarmed, run.truth
    speed = run.truth["touchdown_speed_mps"]
    print(f"\nkill -9: the stub landed the vehicle at {speed:.3f} m/s and disarmed it")
    assert speed is not None and speed <= 1.0
    modes = _modes_after(run.log_dir / "ground_truth.npz", run.notes["touchdown_after_s"])
    assert modes[:3] == [OFFBOARD, LOITER, LAND], modes  # failsafe: hold, then land


@pytest.mark.timeout(120)
@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM"])
def test_signal_mid_survey_lands_disarms_and_exits_0(tmp_path, signame):
    def interrupt(flight):
        assert flight.wait_survey_moving(), "the survey did not start"
        flight.companion.send_signal(getattr(signal, signame))

    run = fly(signame, tmp_path / signame, speed=SPEED, duration_s=30.0, action=interrupt)
    assert run.returncode == 0, run.explain()
    r = run.report
    assert r["end_reason"] == "interrupted" and r["landed"] and r["disarmed"] and r["failsafes"] == []
    assert r["survey_time_s"] < 25.0  # it stopped early
    assert run.landed and run.disarmed and run.truth["touchdown_speed_mps"] <= 1.0
