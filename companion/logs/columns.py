"""The per-tick record of a flight log: column names, widths and their place in one row."""

from __future__ import annotations

__all__ = ["TICK_COLUMNS", "STATE_CODES", "ROW_WIDTH", "column_slices"]

# name -> width (number of floats)
TICK_COLUMNS: dict[str, int] = {
    "t": 1,  # vehicle time of the pose, s
    "position": 3,  # NED m
    "velocity": 3,  # NED m/s
    "q": 4,  # measured attitude, w x y z
    "target_position": 3,  # p_d(gamma), NED m
    "target_velocity": 3,
    "position_error": 1,  # ||p - p_d||, m
    "gamma": 1,
    "gamma_max": 1,
    "planner_state": 1,  # STATE_CODES
    "u_des": 3,  # m/s^2 NED
    "rpy": 3,  # commanded roll, pitch, yaw (rad)
    "thrust": 1,  # commanded normalized thrust
    "hover_thrust": 1,  # estimate in use
    "tick_us": 1,  # compute time of the control tick (pose in -> setpoint out), microseconds
    "latency_us": 1,  # pose frame received -> setpoint sent, microseconds (wall clock)
    "surveying": 1,  # 1 while the survey phase runs, 0 during climb / transit
    "streaming": 1,  # 1 when this pose was answered with a setpoint (the columns above are set)
    "airborne": 1,  # 1 while armed and not on the ground
    "sent_wall_s": 1,  # wall clock right after the setpoint left, s (0 when not streaming)
}
STATE_CODES = {"NONE": 0, "GLOBAL": 1, "LOCAL": 2, "SPIRAL_FIT": 3, "SPIRAL": 4, "FIXED": 5, "START": 6, "TRANSIT": 7}

ROW_WIDTH = sum(TICK_COLUMNS.values())


def column_slices() -> dict[str, int | slice]:
    """Where each column sits in a row: an index for a scalar column, a slice otherwise."""
    out: dict[str, int | slice] = {}
    start = 0
    for name, width in TICK_COLUMNS.items():
        out[name] = start if width == 1 else slice(start, start + width)
        start += width
    return out
