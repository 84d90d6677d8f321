"""``sitl-stub --px4-compat-report``: the PX4 behaviour the stub has, from its own tables.

Rows are computed from what the code dispatches on: the incoming-message table
(``router.HANDLERS``), the command table (``commands.COMMANDS``), the stream table (``telemetry.STREAMS`` and the default rates), the
modes it flies (``Mode.CUSTOM``), the parameter table (``params.PX4_PARAMS``) and the
controller parameters that feed the inner loop live (``gains.GAINS``, ``gains.RATE_K``).
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink2

from sitl_stub.autopilot import Mode
from sitl_stub.commands import COMMANDS
from sitl_stub.config import SimConfig
from sitl_stub.gains import GAINS, RATE_K
from sitl_stub.params import INT32, LIVE, PX4_PARAMS
from sitl_stub.router import HANDLERS
from sitl_stub.telemetry import LOCKSTEP_STREAMS, STREAMS

__all__ = ["compat_rows", "format_compat_report"]


def _msg_name(mid: int) -> str:
    cls = mavlink2.mavlink_map.get(mid)
    return cls.msgname if cls is not None else str(mid)


def _cmd_name(cmd: int) -> str:
    entry = mavlink2.enums["MAV_CMD"].get(cmd)
    return entry.name if entry is not None else str(cmd)


def compat_rows(cfg: SimConfig | None = None) -> list:
    """(section, item, detail) rows."""
    cfg = cfg or SimConfig()
    rows = []
    for mid, handler in sorted(HANDLERS.items(), key=lambda kv: _msg_name(kv[0])):
        rows.append(("handles", _msg_name(mid), handler.__name__.lstrip("_")))
    for cmd, handler in sorted(COMMANDS.items()):
        rows.append(("commands", _cmd_name(cmd), handler.__name__.lstrip("_")))
    for name, mid in STREAMS.items():
        rate = getattr(cfg.telemetry, name)
        detail = f"{rate:g} Hz" if rate > 0 else "on request"
        if name in LOCKSTEP_STREAMS:
            detail += ("; lockstep pose by default" if name == LOCKSTEP_STREAMS[0]
                       else "; lockstep pose once requested (SET_MESSAGE_INTERVAL)")
        rows.append(("streams", _msg_name(mid), detail))
    for name, (main, sub) in Mode.CUSTOM.items():
        rows.append(("modes", name, f"custom main {main} sub {sub}"))
    n_int = sum(1 for t, _ in PX4_PARAMS.values() if t == INT32)
    rows.append(("params", f"{len(PX4_PARAMS)} PX4 parameters",
                 f"{n_int} INT32, {len(PX4_PARAMS) - n_int} REAL32; writes stick; "
                 f"live: {', '.join(LIVE)} + navigator/failsafe ones"))
    live = list(GAINS) + list(RATE_K)
    rows.append(("params", f"{len(live)} controller parameters",
                 "feed the running inner loop; out of PX4's metadata range refused, the "
                 "PARAM_VALUE echo keeps the old value: " + ", ".join(live)))
    return rows


def format_compat_report(rows: list) -> str:
    """A plain-text table."""
    w1 = max(len(r[0]) for r in rows)
    w2 = max(len(r[1]) for r in rows)
    lines = [f"{'what':<{w1}}  {'item':<{w2}}  detail", "-" * (w1 + w2 + 30)]
    lines += [f"{a:<{w1}}  {b:<{w2}}  {c}" for a, b, c in rows]
    return "\n".join(lines)
