"""The MAVLink mission protocol, answered like PX4's ``MavlinkMissionManager``.

Upload: MISSION_COUNT -> MISSION_REQUEST_INT(seq) for each item -> MISSION_ITEM_INT ... ->
MISSION_ACK(ACCEPTED) (count 0 clears).  Download: MISSION_REQUEST_LIST -> MISSION_COUNT ->
MISSION_REQUEST_INT / MISSION_REQUEST -> MISSION_ITEM_INT / MISSION_ITEM.  MISSION_CLEAR_ALL ->
MISSION_ACK.  MISSION_SET_CURRENT (and MAV_CMD_DO_SET_MISSION_CURRENT) -> MISSION_CURRENT.
Mission, fence and rally lists are kept apart (``mission_type``); the mission is flown in
AUTO.MISSION through the navigator, with global items converted to local NED from home.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink2

from sitl_stub.navigator import NavItem

__all__ = ["MissionProtocol"]

M = mavlink2
_FRAMES_REL = (M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT)
_FRAMES_AMSL = (M.MAV_FRAME_GLOBAL_INT, M.MAV_FRAME_GLOBAL)
_FRAMES = _FRAMES_REL + _FRAMES_AMSL + (M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_MISSION)


class MissionProtocol:
    """Stored lists per mission type and the upload in progress, for one ``StubServer``."""

    def __init__(self, server):
        self.server = server
        self.lists = {0: [], 1: [], 2: []}     # mission_type -> MISSION_ITEM_INT fields tuples
        self._upload = None                    # (mission_type, count, items so far, peer)
        self._last_current = None              # (seq, state) last sent in MISSION_CURRENT
        self._next_current_s = 0.0

    def publish_progress(self, now: float) -> None:
        """MISSION_ITEM_REACHED for items reached; MISSION_CURRENT on change and at 1 Hz."""
        nav = self.server.sim.autopilot.nav
        for seq in nav.reached:
            self.server.send(M.MAVLink_mission_item_reached_message(seq))
        nav.reached.clear()
        key = (nav.current, nav.finished, len(nav.items), self.server.sim.autopilot.mode)
        if key != self._last_current or now >= self._next_current_s:
            self._last_current = key
            self._next_current_s = now + 1.0
            self.server.send(self.current_message())

    # -- entry points ------------------------------------------------------------------------
    def count(self, msg) -> None:
        """MISSION_COUNT: start an upload (0 = clear)."""
        mtype = getattr(msg, "mission_type", 0)
        if mtype not in self.lists:
            return self._ack(msg, M.MAV_MISSION_UNSUPPORTED, mtype)
        if msg.count == 0:
            self._store(mtype, [])
            return self._ack(msg, M.MAV_MISSION_ACCEPTED, mtype)
        self._upload = (mtype, msg.count, [], _peer(msg))
        self._request(0, mtype, _peer(msg))

    def item(self, msg) -> None:
        """MISSION_ITEM_INT / MISSION_ITEM of the upload in progress."""
        up = self._upload
        mtype = getattr(msg, "mission_type", 0)
        if up is None or up[0] != mtype:
            return self._ack(msg, M.MAV_MISSION_DENIED, mtype)
        _, count, items, peer = up
        if msg.seq != len(items):   # a repeat or a jump: ask again for the one we need
            return self._request(len(items), mtype, peer)
        fields = _fields(msg)
        if fields is None:
            self._upload = None
            return self._ack(msg, M.MAV_MISSION_INVALID, mtype)
        if fields[1] not in _FRAMES:
            self._upload = None
            return self._ack(msg, M.MAV_MISSION_UNSUPPORTED_FRAME, mtype)
        items.append(fields)
        if len(items) < count:
            return self._request(len(items), mtype, peer)
        self._upload = None
        self._store(mtype, items)
        self._ack(msg, M.MAV_MISSION_ACCEPTED, mtype)

    def request_list(self, msg) -> None:
        """MISSION_REQUEST_LIST: MISSION_COUNT of the stored list."""
        mtype = getattr(msg, "mission_type", 0)
        n = len(self.lists.get(mtype, ()))
        self.server.send(_count_message(*_peer(msg), n, mtype))

    def request(self, msg) -> None:
        """MISSION_REQUEST_INT (MISSION_REQUEST: float item) of one stored item."""
        mtype = getattr(msg, "mission_type", 0)
        items = self.lists.get(mtype, [])
        if not 0 <= msg.seq < len(items):
            return self._ack(msg, M.MAV_MISSION_INVALID_SEQUENCE, mtype)
        seq, frame, cmd, p1, p2, p3, p4, x, y, z, auto = items[msg.seq]
        current = int(mtype == 0 and seq == self.server.sim.autopilot.nav.current)
        ts, tc = _peer(msg)
        if msg.get_msgId() == M.MAVLINK_MSG_ID_MISSION_REQUEST:
            frame = {M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: M.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                     M.MAV_FRAME_GLOBAL_INT: M.MAV_FRAME_GLOBAL}.get(frame, frame)
            x, y = (x * 1e-7, y * 1e-7) if frame in _FRAMES_REL + _FRAMES_AMSL else (x, y)
            self.server.send(M.MAVLink_mission_item_message(ts, tc, seq, frame, cmd, current,
                                                            auto, p1, p2, p3, p4, x, y, z, mtype))
            return
        self.server.send(M.MAVLink_mission_item_int_message(ts, tc, seq, frame, cmd, current,
                                                            auto, p1, p2, p3, p4, x, y, z, mtype))

    def clear_all(self, msg) -> None:
        """MISSION_CLEAR_ALL."""
        mtype = getattr(msg, "mission_type", 0)
        if mtype == M.MAV_MISSION_TYPE_ALL:
            for t in self.lists:
                self._store(t, [])
        elif mtype in self.lists:
            self._store(mtype, [])
        self._ack(msg, M.MAV_MISSION_ACCEPTED, mtype)

    def set_current(self, seq: int) -> bool:
        """MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT; answers MISSION_CURRENT."""
        ok = self.server.sim.autopilot.nav.set_current(int(seq))
        self.server.send(self.current_message())
        return ok

    def current_message(self):
        """MISSION_CURRENT (PX4 sends it periodically and on change)."""
        nav = self.server.sim.autopilot.nav
        total = len(nav.items)
        state = (M.MISSION_STATE_NO_MISSION if total == 0 else M.MISSION_STATE_COMPLETE
                 if nav.finished else M.MISSION_STATE_ACTIVE
                 if self.server.sim.autopilot.mode == "AUTO.MISSION"
                 else M.MISSION_STATE_NOT_STARTED if nav.current == 0 else M.MISSION_STATE_PAUSED)
        seq = min(nav.current, max(total - 1, 0))
        return M.MAVLink_mission_current_message(seq, total, state, 0)

    # -- internals ---------------------------------------------------------------------------
    def _store(self, mtype: int, items: list) -> None:
        self.lists[mtype] = list(items)
        if mtype == 0:
            self.server.sim.autopilot.nav.load([self._nav_item(f) for f in items])

    def _nav_item(self, f) -> NavItem:
        seq, frame, cmd, p1, p2, p3, p4, x, y, z, _ = f
        tel = self.server.telemetry
        if not math.isfinite(z):
            z = math.nan
        if frame in _FRAMES_REL + _FRAMES_AMSL:
            if x == 0 and y == 0:
                n = e = None                        # PX4: lat/lon 0 = here
            else:
                n, e = tel.local_from_global(x * 1e-7, y * 1e-7)
            d = -(z if frame in _FRAMES_REL else z - tel.alt0) if math.isfinite(z) else None
        elif frame == M.MAV_FRAME_LOCAL_NED:
            n, e, d = x * 1e-4, y * 1e-4, z if math.isfinite(z) else None  # x, y: 1e-4 m
        else:
            n = e = d = None
        if cmd == M.MAV_CMD_NAV_LAND:
            d = None
        hold, radius = (v if cmd == 16 and math.isfinite(v) and v > 0 else 0.0 for v in (p1, p2))
        speed = p2 if cmd == M.MAV_CMD_DO_CHANGE_SPEED and math.isfinite(p2) else -1.0
        return NavItem(seq, cmd, (n, e, d), hold, radius, speed)

    def _request(self, seq: int, mtype: int, peer) -> None:
        self.server.send(M.MAVLink_mission_request_int_message(peer[0], peer[1], seq, mtype))

    def _ack(self, msg, result: int, mtype: int) -> None:
        ts, tc = _peer(msg)
        self.server.send(M.MAVLink_mission_ack_message(ts, tc, result, mtype))


def _peer(msg) -> tuple:
    return msg.get_srcSystem(), msg.get_srcComponent()


def _fields(msg):
    """(seq, frame, command, p1..p4, x, y, z, autocontinue) with int x/y, or None if a
    coordinate is infinite (NaN stays: PX4 keeps "unused" fields as sent)."""
    p = (msg.param1, msg.param2, msg.param3, msg.param4)
    x, y, z = msg.x, msg.y, msg.z
    frame = msg.frame
    if msg.get_msgId() == M.MAVLINK_MSG_ID_MISSION_ITEM and frame in _FRAMES_REL + _FRAMES_AMSL:
        if not (math.isfinite(x) and math.isfinite(y)):
            return None
        x, y = int(round(x * 1e7)), int(round(y * 1e7))
    if any(math.isinf(v) for v in p + (z,)):
        return None
    return (msg.seq, frame, msg.command, *p, x, y, z, msg.autocontinue)


def _count_message(ts: int, tc: int, n: int, mtype: int):
    """MISSION_COUNT; the argument list follows the dialect (newer ones add ``opaque_id``)."""
    if "opaque_id" in M.MAVLink_mission_count_message.fieldnames:
        return M.MAVLink_mission_count_message(ts, tc, n, mtype, 0)
    return M.MAVLink_mission_count_message(ts, tc, n, mtype)
