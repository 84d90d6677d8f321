"""COMMAND_LONG / COMMAND_INT and the parameter protocol, answered like PX4.

Every command gets exactly one COMMAND_ACK (to the sender's system/component).  Requested
messages (MAV_CMD_REQUEST_MESSAGE, REQUEST_AUTOPILOT_CAPABILITIES, GET_HOME_POSITION, ...) are
sent right after an ACCEPTED ack.  MAV_CMD_SET_MESSAGE_INTERVAL: param2 > 0 interval in us,
0 default rate, -1 off.  Denials carry a STATUSTEXT reason (queued by the autopilot).
While armed, state-changing commands from a source other than the controlling one are DENIED
(see ``ownership``).
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink2

from sitl_stub.autopilot import MAV_RESULT, MODES_BY_CUSTOM, Mode
from sitl_stub.telemetry import STREAMS

__all__ = ["CommandHandler", "COMMANDS"]

M = mavlink2
_BY_ID = {mid: name for name, mid in STREAMS.items()}
_ACCEPTED = MAV_RESULT["ACCEPTED"]
# FAILURE_UNIT the stub can switch off -> name
_INJECTABLE = {M.FAILURE_UNIT_SENSOR_GPS: "GPS", M.FAILURE_UNIT_SYSTEM_RC_SIGNAL: "RC signal"}


class CommandHandler:
    """Dispatches commands and parameter requests for one ``StubServer``."""

    def __init__(self, server):
        self.server = server
        self.count = 0
        self.results: dict = {}       # (command id, MAV_RESULT) -> count, for inspection

    def handle(self, msg) -> None:
        """One COMMAND_LONG / COMMAND_INT: act, then ACK."""
        self.count += 1
        cmd = msg.command
        int_frame = None
        if msg.get_msgId() == M.MAVLINK_MSG_ID_COMMAND_INT:
            p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z)
            int_frame = msg.frame
        else:
            p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6,
                 msg.param7)
        srv = self.server
        follow = None
        try:
            result = srv.ownership.refuse_command(msg, cmd, p)
            if result is None:
                result, follow = self._dispatch(cmd, p, int_frame)
        except (ValueError, OverflowError, TypeError):
            result = MAV_RESULT["DENIED"]
            srv.say(4, f"Command {cmd} denied: invalid parameters")
        if result == _ACCEPTED:
            srv.ownership.accepted(msg, cmd)
        self.results[(cmd, result)] = self.results.get((cmd, result), 0) + 1
        srv.send(srv.telemetry.command_ack(cmd, result, msg.get_srcSystem(),
                                           msg.get_srcComponent()))
        sim = srv.sim
        for sev, text in sim.autopilot.statustext:
            srv.say(sev, text)
        sim.autopilot.statustext.clear()
        if follow is not None and result == _ACCEPTED:
            follow()

    def _dispatch(self, cmd: int, p, int_frame=None):
        """(MAV_RESULT, follow-up or None) of the handler in ``COMMANDS``."""
        handler = COMMANDS.get(cmd)
        if handler is None:
            return MAV_RESULT["UNSUPPORTED"], None
        sim = self.server.sim
        return handler(self, p, int_frame, sim.autopilot, sim.time_s, sim.dyn.state())

    # -- one method per command: (self, params, COMMAND_INT frame, autopilot, now, state) -----
    def _arm_disarm(self, p, int_frame, ap, now, state):
        action = round(p[0]) if math.isfinite(p[0]) else -1
        if action not in (0, 1):
            self.server.say(3, f"Unsupported ARM_DISARM param: {p[0]:.3f}")
            return MAV_RESULT["UNSUPPORTED"], None
        forced = math.isfinite(p[1]) and round(p[1]) == 21196
        return ap.arm(action == 1, forced, now, state), None

    def _set_mode(self, p, int_frame, ap, now, state):
        srv = self.server
        if not (int(p[0]) & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED):
            srv.say(4, "Mode change denied: only PX4 custom modes")
            return MAV_RESULT["DENIED"], None
        main, sub = int(p[1]), int(p[2]) if math.isfinite(p[2]) else 0
        if main != 4:
            sub = 0
        name = MODES_BY_CUSTOM.get((main, sub))
        if name is None:  # PX4 would switch; the stub has no such mode: transition denied
            srv.say(4, f"Mode {main}/{sub} not supported by the SITL stub")
            return MAV_RESULT["TEMPORARILY_REJECTED"], None
        return ap.set_mode(name, now, state), None

    def _takeoff(self, p, int_frame, ap, now, state):
        return ap.takeoff(p[6], now, state), None

    def _land(self, p, int_frame, ap, now, state):
        self.server.say(6, "Landing at current position")
        return ap.set_mode(Mode.LAND, now, state), None

    def _return_to_launch(self, p, int_frame, ap, now, state):
        return ap.set_mode(Mode.RTL, now, state), None

    def _mission_start(self, p, int_frame, ap, now, state):
        return ap.set_mode(Mode.MISSION, now, state), None

    def _set_mission_current(self, p, int_frame, ap, now, state):
        ok = self.server.router.mission.set_current(int(p[0]))
        return (_ACCEPTED if ok else MAV_RESULT["DENIED"]), None

    def _reposition(self, p, int_frame, ap, now, state):
        return ap.reposition(self._global_target(p, int_frame), p[3], now, state), None

    def _change_speed(self, p, int_frame, ap, now, state):
        return ap.change_speed(p[1]), None

    def _failure(self, p, int_frame, ap, now, state):
        return self._inject_failure(int(p[0]), int(p[1])), None

    def _set_message_interval(self, p, int_frame, ap, now, state):
        srv = self.server
        name = _BY_ID.get(int(p[0]))
        if name is None or name == "counters":
            return MAV_RESULT["DENIED"], None
        us = p[1]
        if us == -1:
            srv.set_interval(name, 0.0)
        elif us == 0:
            srv.set_interval(name, srv.streams.default[name])
        elif us > 0:
            srv.set_interval(name, max(us * 1e-6, 1e-3))
        else:
            return MAV_RESULT["DENIED"], None
        return _ACCEPTED, None

    def _get_message_interval(self, p, int_frame, ap, now, state):
        srv = self.server
        name = _BY_ID.get(int(p[0]))
        if name is None:
            return MAV_RESULT["DENIED"], None
        interval = srv.streams.interval[name]
        us = int(interval * 1e6) if interval > 0 else -1
        return _ACCEPTED, lambda: srv.send(M.MAVLink_message_interval_message(int(p[0]), us))

    def _request_message(self, p, int_frame, ap, now, state):
        return self._request(int(p[0]))

    def _request_capabilities(self, p, int_frame, ap, now, state):
        return self._request(M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)

    def _get_home_position(self, p, int_frame, ap, now, state):
        return self._request(M.MAVLINK_MSG_ID_HOME_POSITION)

    def _inject_failure(self, unit: int, kind: int) -> int:
        """MAV_CMD_INJECT_FAILURE (PX4: only with SYS_FAILURE_EN = 1); the stub injects GPS
        and RC signal off (FAILURE_TYPE_OFF = 1) and their recovery (OK = 0)."""
        srv = self.server
        if srv.params.get("SYS_FAILURE_EN") != 1:
            srv.say(4, "Failure injection disabled")
            return MAV_RESULT["DENIED"]
        if unit not in _INJECTABLE or kind not in (0, 1):
            return MAV_RESULT["UNSUPPORTED"]
        failures = srv.telemetry.failures
        if kind == 1:
            failures.add(unit)
            srv.say(4, f"Failure injected: {_INJECTABLE[unit]} off")
        else:
            failures.discard(unit)
        return _ACCEPTED

    def _global_target(self, p, int_frame):
        """Local NED of a command's lat/lon/alt (COMMAND_INT: 1e7 ints and its frame; COMMAND_LONG:
        degrees, altitude AMSL); NaN/0 entries keep the current value (None)."""
        tel = self.server.telemetry
        lat, lon, alt = p[4], p[5], p[6]
        if int_frame is not None:
            lat, lon = lat * 1e-7, lon * 1e-7
        rel = int_frame in (M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
        n = e = d = None
        if math.isfinite(lat) and math.isfinite(lon) and (lat, lon) != (0, 0):
            if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
                raise ValueError("latitude/longitude out of range")
            n, e = tel.local_from_global(lat, lon)
        if math.isfinite(alt):
            d = -(alt if rel else alt - tel.alt0)
        return n, e, d

    def _request(self, msg_id: int):
        srv = self.server
        tel = srv.telemetry
        if msg_id == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return _ACCEPTED, lambda: srv.send(tel.autopilot_version())
        name = _BY_ID.get(msg_id)
        if name is None:
            return MAV_RESULT["UNSUPPORTED"], None

        def send_now():
            tel.sample_pose()
            srv.send_stream(name)
        return _ACCEPTED, send_now

    # -- parameters -------------------------------------------------------------------------
    def handle_param(self, msg) -> None:
        """PARAM_REQUEST_LIST / PARAM_REQUEST_READ / PARAM_SET (PX4 names, bytewise ints)."""
        srv = self.server
        tel = srv.telemetry
        mid = msg.get_msgId()
        if msg.target_system != srv.sysid and msg.target_system != 0:
            return
        params = srv.params
        if mid == M.MAVLINK_MSG_ID_PARAM_REQUEST_LIST:
            for name in params.names():
                srv.send(tel.param_value(params.wire(name)))
            return
        name = _param_name(msg.param_id)
        if mid == M.MAVLINK_MSG_ID_PARAM_REQUEST_READ:
            if msg.param_index >= 0 and not name:
                name = params.name_at(msg.param_index)
            if name is not None and params.get(name) is not None:
                srv.send(tel.param_value(params.wire(name)))
            return
        if params.get(name) is not None:
            # PARAM_SET: PX4 stores and echoes the value now held (the new one if accepted)
            if not params.set_wire(name, float(msg.param_value), int(msg.param_type)):
                srv.say(4, f"Parameter {name}: value refused")
            srv.send(tel.param_value(params.wire(name)))


def _param_name(raw) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", errors="replace")
    return raw.split("\x00", 1)[0]


# MAV_CMD -> handler (what the stub answers; read by --px4-compat-report)
COMMANDS = {
    M.MAV_CMD_COMPONENT_ARM_DISARM: CommandHandler._arm_disarm,
    M.MAV_CMD_DO_SET_MODE: CommandHandler._set_mode,
    M.MAV_CMD_NAV_TAKEOFF: CommandHandler._takeoff,
    M.MAV_CMD_NAV_LAND: CommandHandler._land,
    M.MAV_CMD_NAV_RETURN_TO_LAUNCH: CommandHandler._return_to_launch,
    M.MAV_CMD_MISSION_START: CommandHandler._mission_start,
    M.MAV_CMD_DO_SET_MISSION_CURRENT: CommandHandler._set_mission_current,
    M.MAV_CMD_DO_REPOSITION: CommandHandler._reposition,
    M.MAV_CMD_DO_CHANGE_SPEED: CommandHandler._change_speed,
    M.MAV_CMD_INJECT_FAILURE: CommandHandler._failure,
    M.MAV_CMD_SET_MESSAGE_INTERVAL: CommandHandler._set_message_interval,
    M.MAV_CMD_GET_MESSAGE_INTERVAL: CommandHandler._get_message_interval,
    M.MAV_CMD_REQUEST_MESSAGE: CommandHandler._request_message,
    M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: CommandHandler._request_capabilities,
    M.MAV_CMD_GET_HOME_POSITION: CommandHandler._get_home_position,
}
