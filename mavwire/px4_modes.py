"""PX4 flight modes in HEARTBEAT.custom_mode (SPEC §9).

``custom_mode = (main << 16) | (sub << 24)``. Main modes: MANUAL 1, ALTCTL 2, POSCTL 3, AUTO 4,
ACRO 5, OFFBOARD 6, STABILIZED 7, RATTITUDE 8; AUTO sub modes READY 1, TAKEOFF 2, LOITER 3,
MISSION 4, RTL 5, LAND 6, (RTGS 7), FOLLOW_TARGET 8, PRECLAND 9; POSCTL sub mode ORBIT 1.
Names follow PX4/QGC: ``"POSCTL"``, ``"AUTO.LOITER"``, ``"OFFBOARD"``...; ``HOLD``, ``LAND``,
``TAKEOFF``, ``RTL``, ``MISSION`` are accepted as aliases of the AUTO sub modes.
"""

from __future__ import annotations

__all__ = ["encode_px4_mode", "decode_px4_mode", "px4_custom_mode", "PX4_MODES"]

_MAIN = {"MANUAL": 1, "ALTCTL": 2, "POSCTL": 3, "AUTO": 4, "ACRO": 5, "OFFBOARD": 6,
         "STABILIZED": 7, "RATTITUDE": 8}
_AUTO_SUB = {"READY": 1, "TAKEOFF": 2, "LOITER": 3, "MISSION": 4, "RTL": 5, "LAND": 6,
             "RTGS": 7, "FOLLOW_TARGET": 8, "PRECLAND": 9}
_POSCTL_SUB = {"ORBIT": 1}

#: Every mode name -> (main, sub).
PX4_MODES: dict[str, tuple[int, int]] = {
    **{name: (main, 0) for name, main in _MAIN.items() if name != "AUTO"},
    **{f"AUTO.{name}": (4, sub) for name, sub in _AUTO_SUB.items()},
    **{f"POSCTL.{name}": (3, sub) for name, sub in _POSCTL_SUB.items()},
}
_ALIASES = {"HOLD": "AUTO.LOITER", "LOITER": "AUTO.LOITER", "LAND": "AUTO.LAND",
            "TAKEOFF": "AUTO.TAKEOFF", "RTL": "AUTO.RTL", "MISSION": "AUTO.MISSION",
            "POSITION": "POSCTL", "ALTITUDE": "ALTCTL"}
_NAMES = {v: k for k, v in PX4_MODES.items()}


def encode_px4_mode(name: str) -> tuple[int, int]:
    """(main, sub) of a PX4 mode name; ``ValueError`` naming the known modes if unknown."""
    key = str(name).strip().upper()
    key = _ALIASES.get(key, key)
    if key not in PX4_MODES:
        raise ValueError(f"unknown PX4 flight mode {name!r} (known: {', '.join(PX4_MODES)})")
    return PX4_MODES[key]


def decode_px4_mode(custom_mode: int) -> str:
    """Mode name for a HEARTBEAT ``custom_mode`` (``"UNKNOWN(main.sub)"`` if not a PX4 mode)."""
    main = (int(custom_mode) >> 16) & 0xFF
    sub = (int(custom_mode) >> 24) & 0xFF
    name = _NAMES.get((main, sub))
    if name is None and main != 4 and main != 3:
        name = _NAMES.get((main, 0))
    return name if name is not None else f"UNKNOWN({main}.{sub})"


def px4_custom_mode(name: str) -> int:
    """SPEC §9: HEARTBEAT ``custom_mode`` word ``(main << 16) | (sub << 24)`` of a mode name."""
    main, sub = encode_px4_mode(name)
    return (main << 16) | (sub << 24)
