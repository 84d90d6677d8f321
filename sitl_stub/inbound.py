"""Edge validation of incoming MAVLink: framing, decoding, signing, target, setpoint values.

``Inbound.frames(datagram)`` yields decoded pymavlink messages that passed every check and
counts everything refused in ``counters`` by reason (never raises):

- ``malformed``: bytes that are not a frame, truncated frames, bad CRC, undecodable payload;
- ``unknown_message``: a well-formed frame of a message id this dialect does not know;
- ``foreign_target``: addressed to another system/component (setpoints need our exact system
  id, commands accept broadcast 0, like PX4's ``mavlink_receiver``);
- ``unsigned`` / ``bad_signature`` / ``replay``: with a signing key, for setpoints and commands
  (``PROTECTED``); a signed frame of any type with a bad signature is refused as well;
- setpoint values (``setpoint_from``): ``nan_setpoint``, ``nonunit_quaternion``,
  ``bad_setpoint`` (thrust outside 0..1, unsupported frame, nothing usable, absurd values).
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink2

from sitl_stub.autopilot import AttitudeSetpoint, PositionSetpoint
from sitl_stub.signing import SignatureVerifier

__all__ = ["Inbound", "DROP_REASONS", "PROTECTED"]

M = mavlink2
DROP_REASONS = ("malformed", "unknown_message", "foreign_target", "unsigned", "bad_signature",
                "replay", "nan_setpoint", "nonunit_quaternion", "bad_setpoint")
PROTECTED = {M.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET, M.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED,
             M.MAVLINK_MSG_ID_SET_POSITION_TARGET_GLOBAL_INT, M.MAVLINK_MSG_ID_COMMAND_LONG,
             M.MAVLINK_MSG_ID_COMMAND_INT}
SETPOINTS = {M.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET, M.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED,
             M.MAVLINK_MSG_ID_SET_POSITION_TARGET_GLOBAL_INT}
_POS_LIMIT_M = 1e5
_VEL_LIMIT = 100.0
_ACC_LIMIT = 100.0


class Inbound:
    """Parser + validator for one endpoint (our system id, optional signing key)."""

    def __init__(self, system_id: int, component_id: int = 1, signing_key: bytes | None = None):
        self.sysid = system_id
        self.compid = component_id
        self.mav = M.MAVLink(None, 0, 0)
        self.verifier = SignatureVerifier(signing_key) if signing_key is not None else None
        self.counters = {k: 0 for k in DROP_REASONS}
        self.counters.update(frames=0, accepted=0)

    def drop(self, reason: str) -> None:
        self.counters[reason] += 1

    def frames(self, data: bytes):
        """Decoded, checked messages of one datagram."""
        n = len(data)
        i = 0
        while i < n:
            b = data[i]
            if b == 0xFD or b == 0xFE:
                if n - i < (12 if b == 0xFD else 8):
                    self.drop("malformed")
                    return
                plen = data[i + 1]
                if b == 0xFD:
                    flags = data[i + 2]
                    length = 12 + plen + (13 if flags & 0x01 else 0)
                    if flags & ~0x01:
                        self.drop("malformed")
                        i += 1
                        continue
                else:
                    length = 8 + plen
                if i + length > n:
                    self.drop("malformed")
                    return
                frame = data[i:i + length]
                i += length
                self.counters["frames"] += 1
                msg = self._decode(frame)
                if msg is not None:
                    self.counters["accepted"] += 1
                    yield msg
            else:
                j = i + 1
                while j < n and data[j] != 0xFD and data[j] != 0xFE:
                    j += 1
                self.drop("malformed")
                i = j

    def _decode(self, frame: bytes):
        if frame[0] == 0xFD:
            msgid = frame[7] | (frame[8] << 8) | (frame[9] << 16)
        else:
            msgid = frame[5]
        if msgid not in M.mavlink_map:
            self.drop("unknown_message")
            return None
        try:
            msg = self.mav.decode(bytearray(frame))
        except Exception:  # pymavlink raises MAVError, struct.error, ... on bad bytes
            self.drop("malformed")
            return None
        if self.verifier is not None:
            signed = frame[0] == 0xFD and frame[2] & 0x01
            if msgid in PROTECTED or signed:
                reason = self.verifier.check(frame)
                if reason is not None:
                    self.drop(reason)
                    return None
            # Only a frame whose signature checked out may steer the endpoint (reply address).
            msg._authenticated = bool(signed)
        ts = getattr(msg, "target_system", None)
        if ts is not None:
            tc = getattr(msg, "target_component", 0)
            if msgid in SETPOINTS:
                ok = ts == self.sysid and tc in (0, self.compid)
            else:
                ok = ts in (0, self.sysid) and tc in (0, self.compid)
            if not ok and msgid != M.MAVLINK_MSG_ID_TIMESYNC:
                self.drop("foreign_target")
                return None
        return msg

    # -- setpoints ----------------------------------------------------------------------------
    def setpoint_from(self, msg, last_thrust: float, local_from_global, home_alt_m: float):
        """AttitudeSetpoint / PositionSetpoint from a setpoint message, or None (counted)."""
        try:
            sp = _setpoint(msg, last_thrust, local_from_global, home_alt_m)
        except _Refused as exc:
            self.drop(exc.reason)
            return None
        return sp


class _Refused(Exception):
    def __init__(self, reason: str):
        self.reason = reason


def _finite(*xs) -> bool:
    return all(isinstance(x, (int, float)) and math.isfinite(x) for x in xs)


def _setpoint(msg, last_thrust, local_from_global, home_alt_m):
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
            norm = math.sqrt(sum(c * c for c in q))
            if abs(norm - 1.0) > 1e-3:
                raise _Refused("nonunit_quaternion")
            q = tuple(c / norm for c in q)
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
        if msg.coordinate_frame != M.MAV_FRAME_LOCAL_NED:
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
    return PositionSetpoint(vals[0], vals[1], vals[2], yaw, yaw_rate)
