"""Edge validation of incoming MAVLink: framing, decoding, signing, target, setpoint values.

Framing, CRC, decoding and signing are the shared ``mavwire.codec`` parser's;
``Inbound.frames(datagram)`` yields the decoded pymavlink messages that passed every check and
counts everything refused in ``counters`` by reason (never raises):

- ``malformed``: bytes that are not a frame, truncated frames, bad CRC, undecodable payload;
- ``unknown_message``: a well-formed frame of a message id this dialect does not know;
- ``foreign_target``: addressed to another system/component (setpoints need our exact system
  id, commands accept broadcast 0, like PX4's ``mavlink_receiver``);
- ``unsigned`` / ``bad_signature`` / ``replayed`` / ``stale_stream`` (``mavwire.signing.Refusal``):
  with a signing key, setpoints and commands (``PROTECTED``) must be signed; a signed frame of
  any type with a bad signature, an old stamp or from a stale stream is refused as well;
- setpoint values (``setpoint_from``): ``nan_setpoint``, ``nonunit_quaternion``,
  ``bad_setpoint`` (thrust outside 0..1, unsupported frame, nothing usable, absurd values).
"""

from __future__ import annotations

import math
import time

from pymavlink.dialects.v20 import common as mavlink2

from mavwire.codec import MavlinkCodec
from mavwire.frames import unit_quaternion
from mavwire.messages import PROTECTED, SETPOINTS
from mavwire.signing import Refusal, SigningConfig
from sitl_stub.autopilot import AttitudeSetpoint, PositionSetpoint

__all__ = ["Inbound", "DROP_REASONS", "PROTECTED"]

M = mavlink2
DROP_REASONS = ("malformed", "unknown_message", "foreign_target",
                *(r.value for r in Refusal), "nan_setpoint", "nonunit_quaternion",
                "bad_setpoint")
#: codec drop reasons that the stub counts under another name
_AS = {"garbage": "malformed", "bad_header": "malformed", "truncated": "malformed",
       "oversized": "malformed", "bad_crc": "malformed", "decode_error": "malformed"}
_NOT_A_FRAME = ("garbage", "truncated", "bad_header")
_POS_LIMIT_M = 1e5
_VEL_LIMIT = 100.0
_ACC_LIMIT = 100.0


class Inbound:
    """Parser + validator for one endpoint (our system id, optional signing).

    ``signing``: a ``SigningConfig`` or just the 32 key bytes (then setpoints and commands must
    be signed, other ids may come unsigned). ``clock``: Unix seconds for signing stamps.
    The codec (``self.codec``) also packs what the endpoint sends, so one signing state holds
    both directions.
    """

    def __init__(self, system_id: int, component_id: int = 1,
                 signing: SigningConfig | bytes | None = None, clock=time.time):
        self.sysid = system_id
        self.compid = component_id
        if isinstance(signing, (bytes, bytearray)):
            signing = SigningConfig(signing, require_signed=PROTECTED)
        self.codec = MavlinkCodec(system_id, component_id, signing, signing_clock=clock)
        self.counters = {k: 0 for k in DROP_REASONS}
        self.counters.update(frames=0, accepted=0)

    @property
    def verifier(self):
        """The signature verifier, or None without signing."""
        return self.codec.verifier

    def drop(self, reason: str) -> None:
        self.counters[reason] += 1

    def frames(self, data: bytes):
        """Decoded, checked messages of one datagram."""
        items = self.codec.feed(data, datagram=True)
        counters = self.counters
        dropped = self.codec.dropped
        if dropped:
            for reason, n in dropped.items():
                counters[_AS.get(reason, reason)] += n
                if reason not in _NOT_A_FRAME:
                    counters["frames"] += n
            dropped.clear()
        counters["frames"] += len(items)
        signing = self.codec.session is not None
        for msg, frame in items:
            if signing:
                # Only a frame whose signature checked out may steer the endpoint (reply address).
                msg._authenticated = bool(frame[0] == 0xFD and frame[2] & 0x01)
            if self._for_us(msg):
                counters["accepted"] += 1
                yield msg

    def _for_us(self, msg) -> bool:
        ts = getattr(msg, "target_system", None)
        if ts is None:
            return True
        msgid = msg.get_msgId()
        tc = getattr(msg, "target_component", 0)
        if msgid in SETPOINTS:
            ok = ts == self.sysid and tc in (0, self.compid)
        else:
            ok = ts in (0, self.sysid) and tc in (0, self.compid)
        if not ok and msgid != M.MAVLINK_MSG_ID_TIMESYNC:
            self.drop("foreign_target")
            return False
        return True

    # -- setpoints ----------------------------------------------------------------------------
    def setpoint_from(self, msg, last_thrust: float, local_from_global, home_alt_m: float,
                      frame_reference=None):
        """AttitudeSetpoint / PositionSetpoint from a setpoint message, or None (counted);
        ``frame_reference()`` -> (position NED, yaw) for body and offset frames."""
        try:
            sp = _setpoint(msg, last_thrust, local_from_global, home_alt_m, frame_reference)
        except _Refused as exc:
            self.drop(exc.reason)
            return None
        return sp


_OFFSET_FRAMES = (M.MAV_FRAME_LOCAL_OFFSET_NED, M.MAV_FRAME_BODY_NED, M.MAV_FRAME_BODY_OFFSET_NED)


def _from_body(sp, frame: int, pos, yaw: float):
    """PX4 mavlink_receiver: BODY_NED / BODY_OFFSET_NED vectors are rotated by the vehicle's
    yaw; positions of the offset and body frames are relative to the current position."""
    c, s = (math.cos(yaw), math.sin(yaw)) if frame != M.MAV_FRAME_LOCAL_OFFSET_NED else (1.0, 0.0)

    def rot(v):
        if v[0] is None or v[1] is None:
            return v
        return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])
    p = rot(sp.position)
    p = tuple(None if a is None else a + b for a, b in zip(p, pos))
    yaw_sp = None if sp.yaw is None else sp.yaw + (yaw if frame != M.MAV_FRAME_LOCAL_OFFSET_NED
                                                   else 0.0)
    return PositionSetpoint(p, rot(sp.velocity), rot(sp.acceleration), yaw_sp, sp.yaw_rate)


class _Refused(Exception):
    def __init__(self, reason: str):
        self.reason = reason


def _finite(*xs) -> bool:
    return all(isinstance(x, (int, float)) and math.isfinite(x) for x in xs)


def _setpoint(msg, last_thrust, local_from_global, home_alt_m, frame_reference=None):
    mid = msg.get_msgId()
    if mid == M.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET:
        mask = msg.type_mask
        use_att = not mask & M.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE
        rate_bits = (M.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE,
                     M.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE,
                     M.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE)
        rates_raw = (msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate)
        q = None
        rates = None
        if use_att:
            q = tuple(msg.q)
            if not _finite(*q):
                raise _Refused("nan_setpoint")
            q = unit_quaternion(q)
            if q is None:
                raise _Refused("nonunit_quaternion")
        elif not all(mask & b for b in rate_bits):
            rates = []
            for bit, r in zip(rate_bits, rates_raw):
                if mask & bit:
                    rates.append(0.0)
                elif not _finite(r):
                    raise _Refused("nan_setpoint")
                elif abs(r) > 50.0:
                    raise _Refused("bad_setpoint")
                else:
                    rates.append(float(r))
            rates = tuple(rates)
        else:
            raise _Refused("bad_setpoint")
        if mask & M.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE:
            thrust = last_thrust
        else:
            body = getattr(msg, "thrust_body", None)   # MAVLink field added after common 1.0
            if mask & 32 and body is not None:
                thrust = -body[2]
            else:
                thrust = msg.thrust
            if not _finite(thrust):
                raise _Refused("nan_setpoint")
            if not 0.0 <= thrust <= 1.0:
                raise _Refused("bad_setpoint")
        return AttitudeSetpoint(q, rates, float(thrust))
    if mid == M.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED:
        if msg.coordinate_frame != M.MAV_FRAME_LOCAL_NED and (
                msg.coordinate_frame not in _OFFSET_FRAMES or frame_reference is None):
            raise _Refused("bad_setpoint")
        pos_raw = (msg.x, msg.y, msg.z)
    elif mid == M.MAVLINK_MSG_ID_SET_POSITION_TARGET_GLOBAL_INT:
        frame = msg.coordinate_frame
        if frame not in (M.MAV_FRAME_GLOBAL_INT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                         M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_RELATIVE_ALT):
            raise _Refused("bad_setpoint")
        n, e = local_from_global(msg.lat_int * 1e-7, msg.lon_int * 1e-7)
        rel = frame in (M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT)
        d = -(msg.alt if rel else msg.alt - home_alt_m)
        pos_raw = (n, e, d)
    else:
        raise _Refused("bad_setpoint")
    mask = msg.type_mask
    vals = []
    groups = ((pos_raw, (1, 2, 4), _POS_LIMIT_M), ((msg.vx, msg.vy, msg.vz), (8, 16, 32), _VEL_LIMIT),
              ((msg.afx, msg.afy, msg.afz), (64, 128, 256), _ACC_LIMIT))
    for raw, bits, limit in groups:
        out = []
        for v, bit in zip(raw, bits):
            if mask & bit:
                out.append(None)
            elif not _finite(v):
                raise _Refused("nan_setpoint")
            elif abs(v) > limit:
                raise _Refused("bad_setpoint")
            else:
                out.append(float(v))
        vals.append(tuple(out))
    if mask & 512 or all(v is None for g in vals for v in g):
        raise _Refused("bad_setpoint")   # force setpoints unsupported, or nothing set
    yaw = None if mask & 1024 else msg.yaw
    yaw_rate = None if mask & 2048 else msg.yaw_rate
    for v in (yaw, yaw_rate):
        if v is not None and not _finite(v):
            raise _Refused("nan_setpoint")
    sp = PositionSetpoint(vals[0], vals[1], vals[2], yaw, yaw_rate)
    if mid == M.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED and msg.coordinate_frame in _OFFSET_FRAMES:
        return _from_body(sp, msg.coordinate_frame, *frame_reference())
    return sp
