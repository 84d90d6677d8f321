"""The fleet report's separation per phase (companion.fleet.phase_tracks) on tracks built by hand."""

import numpy as np
import pytest

from companion.fleet.phase_tracks import PHASES, on_common_clock, phase_codes, phase_separations


def _track(t, north, east, down, codes):
    pos = np.stack([north, east, down], -1).astype(float)
    codes = np.asarray(codes, dtype=int)
    return np.asarray(t, float), pos, codes, (-pos[:, 2] > 0.2) & (codes >= 0)


def test_the_phase_codes_follow_the_flight_logs_phase_events():
    events = [{"kind": "phase", "message": "arming and taking off", "wall_time": 1.0},
              {"kind": "phase", "message": "survey for up to 30 s", "wall_time": 3.0},
              {"kind": "note", "message": "landing", "wall_time": 3.5},  # not a phase event
              {"kind": "phase", "message": "landing", "wall_time": 5.0},
              {"kind": "phase", "message": "landed and disarmed", "wall_time": 7.0}]
    codes = phase_codes(events, np.array([0.5, 1.5, 3.2, 4.0, 5.5, 8.0]))
    want = [-1, PHASES.index("takeoff"), PHASES.index("survey"), PHASES.index("survey"),
            PHASES.index("landing"), -1]
    assert codes.tolist() == want


def test_the_least_distance_of_each_phase_is_found_where_both_are_airborne():
    t = np.linspace(0.0, 10.0, 501)
    survey, landing = PHASES.index("survey"), PHASES.index("landing")
    # member 1 hovers at (0, 0) 2 m up, surveying until t = 8, then lands
    codes1 = np.where(t < 8.0, survey, landing)
    a = _track(t, np.zeros_like(t), np.zeros_like(t), np.full_like(t, -2.0), codes1)
    # member 2 passes east of it: 5 m at t = 0 and t = 10, closest (1.5 m east, 1 m lower) at t = 5
    east = 1.5 + np.abs(t - 5.0) * 0.7
    b = _track(t, np.zeros_like(t), east, np.full_like(t, -1.0), np.full_like(t, survey))
    out = phase_separations({1: a, 2: b})
    assert out["survey"]["min_horizontal_m"] == pytest.approx(1.5, abs=0.02)
    assert out["survey"]["min_3d_m"] == pytest.approx(np.hypot(1.5, 1.0), abs=0.02)
    assert out["survey"]["pair"] == [1, 2]
    # after t = 8 member 1 is landing: its least distance there is at t = 8 (1.5 + 2.1 m east)
    assert out["landing"]["min_horizontal_m"] == pytest.approx(1.5 + 3.0 * 0.7, abs=0.02)
    assert out["airborne"]["min_horizontal_m"] == pytest.approx(1.5, abs=0.02)
    assert out["takeoff"]["min_horizontal_m"] is None and out["over_ground"]["min_horizontal_m"] is None


def test_a_member_on_the_ground_counts_only_over_ground():
    t = np.linspace(0.0, 4.0, 201)
    survey = PHASES.index("survey")
    airborne = _track(t, np.zeros_like(t), np.zeros_like(t), np.full_like(t, -2.0), np.full_like(t, survey))
    grounded = _track(t, np.zeros_like(t), np.full_like(t, 0.5), np.zeros_like(t), np.full_like(t, survey))
    out = phase_separations({1: airborne, 2: grounded})
    assert out["airborne"]["min_horizontal_m"] is None and out["survey"]["min_horizontal_m"] is None
    assert out["over_ground"]["min_horizontal_m"] == pytest.approx(0.5)


def test_tracks_that_never_overlap_in_time_share_no_clock():
    assert on_common_clock(np.array([0.0, 1.0]), np.zeros((2, 3)), np.array([2.0, 3.0]), np.zeros((2, 3))) is None
    grid, qa, qb = on_common_clock(np.array([0.0, 2.0]), np.array([[0, 0, 0], [2, 0, 0]], float),
                                   np.array([1.0, 3.0]), np.array([[0, 0, 0], [0, 2, 0]], float))
    assert grid[0] == 1.0 and grid[-1] < 2.0
    assert qa[0].tolist() == [1.0, 0.0, 0.0] and qb[0].tolist() == [0.0, 0.0, 0.0]
