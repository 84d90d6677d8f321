"""Which handler answers which incoming MAVLink message (the stub's message table).

``HANDLERS`` maps message ids to ``Router`` methods; ``--px4-compat-report`` reads it.
PING is answered like PX4's ``mavlink_receiver`` (a ping to all is echoed to its sender);
MAVLink FTP is answered at once with a NAK "file not found" (PX4 for a file it does not have),
so a ground station falls back to the parameter protocol instead of waiting for a timeout.
"""

from __future__ import annotations

import struct

from pymavlink.dialects.v20 import common as mavlink2

from sitl_stub.mission import MissionProtocol

__all__ = ["Router", "HANDLERS"]

M = mavlink2
_FTP_ACK, _FTP_NAK, _FTP_FILE_NOT_FOUND, _FTP_FAIL = 128, 129, 10, 1
_FTP_SESSION_OPS = (1, 2)          # TerminateSession, ResetSessions: acked


class Router:
    """Routes one StubServer's accepted messages to the handlers of ``HANDLERS``."""

    def __init__(self, server):
        self.server = server
        self.mission = MissionProtocol(server)
        self.handled = {}                  # handler (a HANDLERS value) -> messages handled

    def handle(self, msg) -> None:
        handler = HANDLERS.get(msg._header.msgId)
        if handler is None:
            return
        handled = self.handled
        handled[handler] = handled.get(handler, 0) + 1
        handler(self, msg)

    # -- handlers -----------------------------------------------------------------------------
    def _setpoint(self, msg) -> None:
        srv = self.server
        if not srv.ownership.allow_setpoint(msg):
            return                          # another source controls the vehicle
        sim = srv.sim
        last = sim.autopilot.setpoint
        last_thrust = getattr(last, "thrust", sim.hover) if last is not None else sim.hover
        sp = srv.inbound.setpoint_from(msg, last_thrust, srv.telemetry.local_from_global,
                                       srv.telemetry.alt0, srv.sim.frame_reference)
        if sp is not None:
            sim.autopilot.offer_setpoint(sp, sim.time_s)
            srv.setpoints_received += 1
            if srv.lockstep is not None:
                srv._lockstep_engaged = True
                srv.lockstep.notify(getattr(msg, "time_boot_ms", None))

    def _command(self, msg) -> None:
        self.server.commands.handle(msg)

    def _timesync(self, msg) -> None:
        if msg.tc1 == 0:
            srv = self.server
            srv.send(srv.telemetry.timesync(msg.ts1, msg.get_srcSystem(), msg.get_srcComponent()))

    def _param(self, msg) -> None:
        self.server.commands.handle_param(msg)

    def _mission_count(self, msg) -> None:
        self.mission.count(msg)

    def _mission_item(self, msg) -> None:
        self.mission.item(msg)

    def _mission_request_list(self, msg) -> None:
        self.mission.request_list(msg)

    def _mission_request(self, msg) -> None:
        self.mission.request(msg)

    def _mission_clear_all(self, msg) -> None:
        self.mission.clear_all(msg)

    def _mission_set_current(self, msg) -> None:
        self.mission.set_current(msg.seq)

    def _manual_control(self, msg) -> None:
        """PX4: x, y, r in -1000..1000, z throttle 0..1000 (500 = hold altitude)."""
        if msg.target not in (0, self.server.sysid) or (
                M.FAILURE_UNIT_SYSTEM_RC_SIGNAL in self.server.telemetry.failures):
            return
        sticks = tuple(max(-1.0, min(1.0, v / 1000.0)) for v in (msg.x, msg.y, msg.z, msg.r))
        sticks = (sticks[0], sticks[1], max(0.0, sticks[2]), sticks[3])
        sim = self.server.sim
        sim.autopilot.offer_sticks(sticks, sim.time_s)

    def _ignore(self, msg) -> None:
        return None

    def _ping(self, msg) -> None:
        if msg.target_system == 0 and msg.target_component == 0:
            self.server.send(M.MAVLink_ping_message(msg.time_usec, msg.seq, msg.get_srcSystem(),
                                                    msg.get_srcComponent()))

    def _ftp(self, msg) -> None:
        payload = bytes(msg.payload)
        seq, session, opcode = struct.unpack_from("<HBB", payload)
        if opcode in (_FTP_ACK, _FTP_NAK):
            return
        if opcode in _FTP_SESSION_OPS:
            reply, data = _FTP_ACK, b""
        else:
            reply, data = _FTP_NAK, bytes([_FTP_FILE_NOT_FOUND if opcode in (3, 4, 5, 6, 7, 8,
                                                                            11, 14)
                                           else _FTP_FAIL])
        out = struct.pack("<HBBBBBBI", (seq + 1) & 0xFFFF, session, reply, len(data), opcode,
                          0, 0, 0) + data
        out = out + bytes(251 - len(out))
        self.server.send(M.MAVLink_file_transfer_protocol_message(0, msg.get_srcSystem(),
                                                                  msg.get_srcComponent(),
                                                                  list(out)))


# message id -> handler (what the stub answers; read by --px4-compat-report)
HANDLERS = {
    M.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET: Router._setpoint,
    M.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED: Router._setpoint,
    M.MAVLINK_MSG_ID_SET_POSITION_TARGET_GLOBAL_INT: Router._setpoint,
    M.MAVLINK_MSG_ID_COMMAND_LONG: Router._command,
    M.MAVLINK_MSG_ID_COMMAND_INT: Router._command,
    M.MAVLINK_MSG_ID_TIMESYNC: Router._timesync,
    M.MAVLINK_MSG_ID_PARAM_REQUEST_LIST: Router._param,
    M.MAVLINK_MSG_ID_PARAM_REQUEST_READ: Router._param,
    M.MAVLINK_MSG_ID_PARAM_SET: Router._param,
    M.MAVLINK_MSG_ID_MISSION_COUNT: Router._mission_count,
    M.MAVLINK_MSG_ID_MISSION_ITEM_INT: Router._mission_item,
    M.MAVLINK_MSG_ID_MISSION_ITEM: Router._mission_item,
    M.MAVLINK_MSG_ID_MISSION_REQUEST_LIST: Router._mission_request_list,
    M.MAVLINK_MSG_ID_MISSION_REQUEST_INT: Router._mission_request,
    M.MAVLINK_MSG_ID_MISSION_REQUEST: Router._mission_request,
    M.MAVLINK_MSG_ID_MISSION_CLEAR_ALL: Router._mission_clear_all,
    M.MAVLINK_MSG_ID_MISSION_SET_CURRENT: Router._mission_set_current,
    M.MAVLINK_MSG_ID_MISSION_ACK: Router._ignore,
    M.MAVLINK_MSG_ID_PING: Router._ping,
    M.MAVLINK_MSG_ID_MANUAL_CONTROL: Router._manual_control,
    M.MAVLINK_MSG_ID_FILE_TRANSFER_PROTOCOL: Router._ftp,
}
