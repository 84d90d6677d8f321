"""Lockstep survives a slow tick (issue 13): a client that stalls mid-flight at 50x is not
failsafed; one silent for longer than COM_OF_LOSS_T of wall time still is."""

from __future__ import annotations

import asyncio
import socket
import time

import pytest
from pymavlink.dialects.v20 import common as M

from sitl_stub.server import StubServer

SPEED = 50.0


class StampedClient:
    """A companion-like client: answers each LOCAL_POSITION_NED with a SET_ATTITUDE_TARGET
    stamped with the pose's ``time_boot_ms`` (an altitude hold around 2 m)."""

    def __init__(self, hover: float) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.mav = M.MAVLink(None, 255, 191)
        self.parser = M.MAVLink(None)
        self.parser.robust_parsing = True
        self.hover = hover
        self.target = None
        self.texts: list[str] = []
        self.acks: list = []

    @property
    def addr(self):
        return self.sock.getsockname()

    def send(self, msg) -> None:
        self.sock.sendto(msg.pack(self.mav), self.target)
        self.mav.seq = (self.mav.seq + 1) & 0xFF

    def _drain(self) -> list:
        out = []
        while True:
            try:
                data, _ = self.sock.recvfrom(65536)
            except BlockingIOError:
                return out
            for m in self.parser.parse_buffer(data) or []:
                kind = m.get_type()
                if kind == "STATUSTEXT":
                    self.texts.append(m.text)
                elif kind == "COMMAND_ACK":
                    self.acks.append(m)
                elif kind == "LOCAL_POSITION_NED":
                    out.append(m)

    def answer(self, pose) -> None:
        thrust = self.hover + 0.3 * (pose.z + 2.0) + 0.2 * pose.vz  # NED: z = -2 m is 2 m up
        self.send(M.MAVLink_set_attitude_target_message(
            pose.time_boot_ms, 1, 1, 7, [1.0, 0.0, 0.0, 0.0], 0, 0, 0,
            min(max(thrust, 0.05), 0.95)))

    async def fly(self, wall_s: float) -> int:
        """Answer every pose for ``wall_s`` wall seconds; the number answered."""
        n = 0
        end = time.monotonic() + wall_s
        while time.monotonic() < end:
            poses = self._drain()
            if poses:
                self.answer(poses[-1])
                n += 1
            await asyncio.sleep(0.0005)
        return n

    async def command(self, command: int, *params: float) -> int:
        self.acks.clear()
        p = list(params) + [0.0] * (7 - len(params))
        self.send(M.MAVLink_command_long_message(1, 1, command, 0, *p))
        for _ in range(400):
            await self.fly(0.005)
            for a in self.acks:
                if a.command == command:
                    return a.result
        raise TimeoutError(f"no COMMAND_ACK for {command}")


async def _airborne(stub: StubServer, client: StampedClient) -> None:
    """Stream, enter OFFBOARD, arm, climb to ~2 m in lockstep."""
    client.target = ("127.0.0.1", stub.port)
    client.send(M.MAVLink_set_attitude_target_message(0, 1, 1, 7, [1, 0, 0, 0], 0, 0, 0, 0.1))
    await client.fly(0.1)
    assert await client.command(M.MAV_CMD_DO_SET_MODE, 1, 6) == 0
    assert await client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    t0 = stub.time_s
    while stub.time_s < t0 + 3.0:
        await client.fly(0.05)
    assert stub.mode == "OFFBOARD" and stub.armed
    assert stub.ground_truth()["position_ned"][2] < -1.0  # flying


@pytest.mark.timeout(60)
async def test_a_half_second_stall_at_50x_is_no_failsafe():
    stub = StubServer(bind_port=0, speed=SPEED, lockstep=True)
    client = StampedClient(stub.sim.hover)
    stub.remote = client.addr
    await stub.start()
    try:
        await _airborne(stub, client)
        timeouts0 = stub.counters["lockstep_timeouts"]
        t_before = stub.time_s
        await asyncio.sleep(0.5)                    # the client stalls: 0.5 s of wall time
        t_after_stall = stub.time_s
        answered = await client.fly(1.0)            # and comes back
        c = stub.counters
        assert answered > 20
        assert stub.mode == "OFFBOARD" and stub.armed, client.texts
        assert not any("ailsafe" in t for t in client.texts), client.texts
        # the stall released lockstep once and was flown at real time: about 0.5 s of vehicle
        # time went by (a free run at 50x would have been 25 s)
        assert c["lockstep_timeouts"] == timeouts0 + 1
        assert stub.clock.real_time_spells == 1
        assert 0.2 <= t_after_stall - t_before <= 0.75
        assert c["lockstep_real_time_s"] <= 0.75
        assert stub.clock.speed == SPEED            # back to full speed in lockstep
        assert stub.ground_truth()["position_ned"][2] < -1.0
    finally:
        await stub.stop()
        client.sock.close()


@pytest.mark.timeout(60)
async def test_a_client_silent_longer_than_the_loss_time_is_still_failsafed():
    stub = StubServer(bind_port=0, speed=SPEED, lockstep=True)
    client = StampedClient(stub.sim.hover)
    stub.remote = client.addr
    await stub.start()
    try:
        await _airborne(stub, client)
        t_before = stub.time_s
        last_in = [0.0]  # the last vehicle time the poll saw OFFBOARD

        def left(s) -> bool:
            if s.mode == "OFFBOARD":
                last_in[0] = s.time_s - t_before
                return False
            return True

        assert await stub.wait_until(left, 3.0)
        first_out = stub.time_s - t_before
        client._drain()
        assert any("no offboard signal" in t for t in client.texts), client.texts
        # COM_OF_LOSS_T (1 s) after the last setpoint, counted at real time after the release:
        # the loss lies between the last poll in OFFBOARD (the clock at real time: exact to a
        # poll) and the first poll out of it (the clock back at full speed: may overshoot)
        assert 0.85 <= last_in[0] <= 1.3
        assert first_out >= 0.9
        assert stub.clock.speed == SPEED            # out of OFFBOARD: full speed again
    finally:
        await stub.stop()
        client.sock.close()
