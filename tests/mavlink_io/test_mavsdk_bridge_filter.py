"""The raw bridge passes MAVSDK only what its plugins use: the pose and sensor streams the
backend reads itself (``NOT_FOR_MAVSDK``) stay out, everything else arrives in order, batched."""

from __future__ import annotations

import asyncio

from pymavlink.dialects.v20 import common as M

from companion.mavlink_io.mavsdk_bridge import NOT_FOR_MAVSDK, RawBridge


class _Core:
    def __init__(self):
        self.passed: list[bytes] = []

    def add_any_connection_with_handle(self, url):
        return 1

    def subscribe_raw_bytes_to_be_sent(self, cb):
        return 2

    def pass_received_raw_bytes(self, data: bytes) -> None:
        self.passed.append(data)


class _Codec:
    signing = None
    dialect = M


class _Transport:
    def __init__(self):
        self.codec = _Codec()
        self.observers, self.batch_end = [], None

    def add_frame_observer(self, obs):
        self.observers.append(obs)

    def set_batch_end_handler(self, h):
        self.batch_end = h


def _frames():
    mav = M.MAVLink(None, srcSystem=1, srcComponent=1)
    msgs = [M.MAVLink_heartbeat_message(2, 12, 0, 0, 0, 3),
            M.MAVLink_local_position_ned_message(10, 1, 2, 3, 0, 0, 0),
            M.MAVLink_attitude_quaternion_message(10, 1, 0, 0, 0, 0, 0, 0),
            M.MAVLink_highres_imu_message(10, *([0.0] * 13), 0),
            M.MAVLink_attitude_message(10, 0, 0, 0, 0, 0, 0),
            M.MAVLink_command_ack_message(400, 0),
            M.MAVLink_extended_sys_state_message(0, 1),
            M.MAVLink_statustext_message(6, b"ok")]
    return [(m.get_msgId(), bytes(m.pack(mav))) for m in msgs]


def test_pose_and_sensor_frames_do_not_reach_mavsdk():
    core, tr = _Core(), _Transport()
    bridge = RawBridge(core, tr, asyncio.new_event_loop())
    frames = _frames()
    for _, f in frames:
        tr.observers[0]("rx", 0.0, f)
    tr.batch_end()
    expected = b"".join(f for mid, f in frames if mid not in NOT_FOR_MAVSDK)
    assert core.passed == [expected]
    assert bridge.to_mavsdk == sum(1 for mid, _ in frames if mid not in NOT_FOR_MAVSDK) == 4
    # a read of pose frames only: no call into MAVSDK at all
    for mid, f in frames:
        if mid in NOT_FOR_MAVSDK:
            tr.observers[0]("rx", 0.0, f)
    tr.batch_end()
    assert len(core.passed) == 1
