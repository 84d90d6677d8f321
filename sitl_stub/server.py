"""Asyncio MAVLink endpoint that speaks like PX4 SITL, around one ``Simulation``.

Usage in-process (tests, the companion's end-to-end tests)::

    async with StubServer(SimConfig(), bind_port=0, remote=("127.0.0.1", client_port),
                          speed=10.0) as stub:
        stub.port            # the UDP port the stub listens on
        stub.counters        # drops by reason, setpoints, commands, lockstep waits, ...
        stub.ground_truth()  # true NED state, mode, armed, landed
        await stub.wait_until(lambda s: s.armed, timeout=5.0)

Defaults follow PX4 SITL instance ``I``: bind UDP ``14580+I``, send to ``127.0.0.1:14540+I``,
system id ``1+I``; replies go where the last valid frame came from.  One task runs the simulation: it steps the physics up to the next event (a telemetry
message due, a 100 Hz log row), publishes, and sleeps as the clock says; datagrams are handled
between events.  In lockstep, each pose the client ticks on (``StreamSchedule.lockstep``) waits
(at most ``lockstep_timeout_s`` wall) for the next setpoint while a setpoint stream is alive; a
timeout releases lockstep until the next setpoint and, in OFFBOARD, paces the simulation at real
time (``clock``).  Before a stream engages lockstep the socket is read after every pose, so the
first setpoint engages it at the next pose (issue 13); ``exclusive_loop`` (``sitl-stub``) waits
for each answer in a blocking ``poll`` on the socket (``outbox.SocketReader``) instead of an
event-loop pass.  Outgoing frames go in datagrams of up to ~1.4 kB (as PX4's UDP link), all the
frames of a pose in one (``outbox.Outbox``): a client wakes once per pose, not once per event.
"""

from __future__ import annotations

import asyncio
import math
import os
import socket
import time

from pymavlink.dialects.v20 import common as mavlink2

from mavwire.errors import InputError
from mavwire.keys import load_key_file
from mavwire.packing import FrameWriter
from mavwire.signing import SigningConfig
from sitl_stub.clock import Lockstep, SimClock
from sitl_stub.commands import CommandHandler
from sitl_stub.config import SimConfig, load_sim_config
from sitl_stub.groundtruth import LOG_RATE_HZ, GroundTruthLog
from sitl_stub.inbound import Inbound
from sitl_stub.outbox import Outbox, SocketReader
from sitl_stub.ownership import Ownership
from sitl_stub.params import ParamStore
from sitl_stub.publisher import Publisher
from sitl_stub.router import Router
from sitl_stub.sim import Simulation
from sitl_stub.streams import StreamSchedule
from sitl_stub.tlog import TlogWriter
from sitl_stub.telemetry import LOCKSTEP_STREAMS, STREAMS, Telemetry
from sitl_stub.urls import resolve_endpoint

__all__ = ["StubServer", "EndpointError"]

M = mavlink2
_MAX_CHUNK_S = 0.05


class EndpointError(InputError):
    """The UDP endpoint cannot be opened (port in use, bad address)."""


class _Protocol(asyncio.DatagramProtocol):
    def __init__(self, server: "StubServer"):
        self.server = server

    def datagram_received(self, data, addr):
        self.server._on_datagram(data, addr)

    def error_received(self, exc):
        self.server.outbox.tx_errors += 1


class StubServer:
    """The PX4-like MAVLink vehicle: simulation + endpoint + clock (async context manager)."""

    def __init__(self, config: SimConfig | str | None = None, url: str | None = None,
                 instance: int = 0, speed: float = 1.0, lockstep: bool = False,
                 signing_key: bytes | str | SigningConfig | None = None, *, log_path=None,
                 tlog_path=None,
                 bind_port: int | None = None, remote: tuple | None = None,
                 bind_host: str | None = None, duration_s: float | None = None,
                 signing_clock=time.time, exclusive_loop: bool = False):
        """``signing_key``: key bytes, a key file (state kept in ``<file>.state``) or a
        ``SigningConfig``; ``signing_clock``: Unix seconds for signing stamps (tests);
        ``tlog_path``: record every frame sent and accepted, stamped in sim time;
        ``exclusive_loop``: the server is its event loop's only task (``sitl-stub``), so a
        lockstep wait may block on the socket instead of passing through the loop."""
        if not 0 <= instance <= 200:
            raise InputError(f"instance must be within 0..200, got {instance}")
        if not (speed > 0.0):
            raise InputError(f"speed must be positive (inf = as fast as possible), got {speed}")
        if isinstance(config, (str, os.PathLike)):
            config = load_sim_config(config)
        if isinstance(signing_key, (str, os.PathLike)):
            signing_key = load_key_file(signing_key)
        self.cfg = config or SimConfig()
        self.instance = instance
        self.sysid = 1 + instance
        host, port, rem = resolve_endpoint(url, instance)
        self.bind_addr = (bind_host or host, port if bind_port is None else bind_port)
        self.remote = tuple(remote) if remote is not None else rem
        self.sim = Simulation(self.cfg)
        self.telemetry = Telemetry(self.sim, self.sysid)
        # One codec receives and sends: one signing state (``<key>.state``) for both ways.
        self.inbound = Inbound(self.sysid, 1, signing_key, clock=signing_clock)
        self.codec = self.inbound.codec
        self.mav = self.codec.mav       # sequence number and ids shared with the fast packer
        self.publisher = Publisher(self, {} if signing_key is not None else
                                   self.telemetry.fast_frames(FrameWriter(self.mav)))
        self.speed = speed
        self.duration_s = duration_s      # stop simulating at this sim time (None: never)
        self.clock = SimClock(speed)
        self.lockstep = Lockstep(self.cfg.lockstep_timeout_s) if lockstep else None
        self._lockstep_engaged = False
        self.commands = CommandHandler(self)
        self.ownership = Ownership(self)      # who may command the armed vehicle
        self.rx_addr = None                   # where the frame being handled came from
        self.params = ParamStore(self.sim, self.sysid)
        self.router = Router(self)
        self.log = GroundTruthLog(log_path) if log_path is not None else None
        self.tlog = (TlogWriter(tlog_path, self.telemetry.boot_unix_us)
                     if tlog_path is not None else None)
        rates = self.cfg.telemetry
        self.streams = StreamSchedule({n: getattr(rates, n) for n in STREAMS}, LOCKSTEP_STREAMS)
        self.setpoints_received = self.pose_ticks = 0
        self._sock = self._transport = self._task = self._reader = None
        self.outbox = Outbox(lambda: self.sim.time_s, self.tlog)
        self._exclusive = exclusive_loop
        self._stopping = False
        self._last_hb_wall = 0.0
        self.error: BaseException | None = None
        self.last_handler_error: BaseException | None = None

    # -- lifecycle ------------------------------------------------------------------------------
    async def start(self) -> "StubServer":
        """Open the UDP socket and start simulating."""
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.bind(self.bind_addr)
        except OSError as exc:
            sock.close()
            raise EndpointError(f"cannot bind UDP {self.bind_addr[0] or '0.0.0.0'}:"
                                f"{self.bind_addr[1]} ({exc.strerror or exc})") from exc
        sock.setblocking(False)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 20)
        self._sock = self.outbox.sock = sock
        self._reader = SocketReader(sock, self._on_datagram)
        loop = asyncio.get_running_loop()
        self._transport, _ = await loop.create_datagram_endpoint(lambda: _Protocol(self),
                                                                 sock=sock)
        self.clock.rebase(self.sim.time_s)
        self._task = asyncio.create_task(self._run(), name="sitl-stub-sim")
        return self

    async def stop(self) -> None:
        """Stop simulating, close the socket, write the log."""
        self._stopping = True
        if self.lockstep is not None:
            self.lockstep.notify()
        if self._task is not None:
            try:
                await self._task
            except asyncio.CancelledError:
                pass
            self._task = None
        self.flush()
        if self._transport is not None:
            self._transport.close()
            self._transport = None
        self.codec.close()
        if self.log is not None:
            self.log.save(self.counters)
        if self.tlog is not None:
            self.tlog.close()

    async def __aenter__(self) -> "StubServer":
        return await self.start()

    async def __aexit__(self, *exc) -> None:
        await self.stop()

    # -- inspection -----------------------------------------------------------------------------
    @property
    def finished(self) -> bool:
        """The simulation task ended (``duration_s`` reached, or an error)."""
        return self._task is not None and self._task.done()

    @property
    def port(self) -> int:
        """UDP port the stub is bound to (after start)."""
        return self._sock.getsockname()[1]

    @property
    def client_url(self) -> str:
        """URL a client listening where the stub sends would use (MAVSDK ``udpin://``)."""
        return f"udpin://{self.remote[0]}:{self.remote[1]}"

    @property
    def tx_errors(self) -> int:
        """Datagrams the socket refused (sending, or an ICMP error of an earlier send)."""
        return self.outbox.tx_errors + (self._reader.errors if self._reader is not None else 0)

    @property
    def armed(self) -> bool:
        return self.sim.autopilot.armed

    @property
    def mode(self) -> str:
        return self.sim.autopilot.mode

    @property
    def landed(self) -> bool:
        return self.sim.autopilot.landed

    @property
    def time_s(self) -> float:
        return self.sim.time_s

    @property
    def counters(self) -> dict:
        """Frames dropped by reason, frames/setpoints/commands accepted, lockstep, sends."""
        c = dict(self.inbound.counters)
        c["setpoints"] = self.setpoints_received
        c["commands"] = self.commands.count
        c["other_controller"] = self.ownership.refused_setpoints
        c["other_controller_commands"] = self.ownership.refused_commands
        c["tx_errors"] = self.tx_errors
        c["pose_ticks"] = self.pose_ticks
        if self.lockstep is not None:
            c.update(self.lockstep.counters(), lockstep_real_time_s=round(self.clock.real_time_s, 3))
        c.update({f"sent_{k}": v for k, v in self.streams.sent.items()})
        return c

    def ground_truth(self) -> dict:
        """True state now (see ``Simulation.truth``)."""
        return self.sim.truth()

    async def wait_until(self, predicate, timeout: float = 10.0, poll_s: float = 0.005) -> bool:
        """Wait (wall time) until ``predicate(self)`` holds; False on timeout."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.error is not None:
                raise self.error
            if predicate(self):
                return True
            await asyncio.sleep(poll_s)
        return bool(predicate(self))

    # -- output ---------------------------------------------------------------------------------
    def send(self, msg) -> None:
        """Pack (and sign) ``msg`` and queue it for the current remote (see ``flush``)."""
        self.outbox.queue(self.codec.encode(msg), self.remote)

    def flush(self) -> None:
        """Send the queued frames as one datagram to the current remote."""
        self.outbox.flush(self.remote)

    def say(self, severity: int, text: str) -> None:
        """STATUSTEXT, as PX4's mavlink_log_* would."""
        self.send(self.telemetry.statustext(severity, text))

    def send_stream(self, name: str) -> None:
        """Build and send one message of stream ``name`` now."""
        self.publisher.send_stream(name)

    def set_interval(self, name: str, interval_s: float) -> None:
        """Stream period (s), 0 = off (see ``StreamSchedule``)."""
        self.streams.set_interval(name, interval_s, self.sim.time_s)

    # -- input ----------------------------------------------------------------------------------
    def _on_datagram(self, data: bytes, addr) -> None:
        self.rx_addr = (addr[0], addr[1])
        try:
            for msg in self.inbound.frames(data):
                # Like PX4, replies go where the last frame came from; with a signing key only a
                # validly signed frame may move them (an unsigned heartbeat must not redirect
                # the telemetry to whoever sent it).
                if self.remote != addr and (self.inbound.verifier is None
                                            or getattr(msg, "_authenticated", False)):
                    self.flush()
                    self.remote = (addr[0], addr[1])
                if self.tlog is not None:
                    self.tlog.write(msg.get_msgbuf(), self.sim.time_s)
                self.router.handle(msg)
        except Exception as exc:  # a bug must not kill the endpoint; count it, keep going
            self.inbound.counters["malformed"] += 1
            self.last_handler_error = exc
            self.say(3, f"stub: error handling frame: {type(exc).__name__}")
        self.flush()

    # -- the simulation task ----------------------------------------------------------------------
    async def _run(self) -> None:
        try:
            await self._loop()
        except asyncio.CancelledError:
            raise
        except BaseException as exc:  # surfaced through wait_until / the CLI
            self.error = exc
            raise

    async def _loop(self) -> None:
        sim = self.sim
        ap = sim.autopilot
        dt = sim.dt
        clock = self.clock
        lockstep = self.lockstep
        log = self.log
        log_period = 1.0 / LOG_RATE_HZ
        next_log = 0.0
        if log is not None:
            log.append(sim)
            next_log = log_period
        end = self.duration_s if self.duration_s is not None else math.inf
        while not self._stopping and sim.time_s < end - 1e-9:
            t = sim.time_s
            t_next = self.streams.next_time(min(t + _MAX_CHUNK_S, end))
            if log is not None and next_log < t_next:
                if lockstep is not None and self._lockstep_engaged:  # no pass per log row
                    next_log = sim.run_rows(t_next, next_log, log_period, log.append)
                else:
                    t_next = next_log
            t = sim.time_s
            # Same 1e-9 s tolerance as StreamSchedule.due: n == 0 only when something is due
            # now (e.g. the first messages at t = 0), so every pass makes progress.
            n = int(math.ceil((t_next - t - 1e-9) / dt))
            if n > 0:
                sim.run_steps(n)
            t = sim.time_s
            count = ap.setpoint_count
            pose = self.publisher.publish_due(t)
            if log is not None and t >= next_log - 1e-9:
                log.append(sim)
                next_log += log_period
                if next_log <= t:
                    next_log = t + log_period
            self.router.mission.publish_progress(t)
            if ap.statustext:
                for sev, text in ap.statustext:
                    self.say(sev, text)
                ap.statustext.clear()
            if pose:  # one datagram per pose: frames in between wait for it or the next yield
                self.flush()
            engaging = False
            if pose and lockstep is not None and not self._lockstep_engaged:
                # Before the stream, the loop reads its socket only when it yields (every
                # ``yield_every_s`` of wall time, tens of poses at full speed): a first setpoint
                # read at once engages lockstep at the next pose, not tens of poses later.
                self._reader.read_pending()
                engaging = self._lockstep_engaged
            if pose and lockstep is not None and self._lockstep_engaged:
                ms = self.telemetry.ms()
                if not ap.offboard_signal(t):
                    self._lockstep_engaged = False
                elif ap.setpoint_count == count or (engaging and not lockstep.answered(ms)):
                    if self._exclusive:   # no loop pass: it still runs every yield_every_s
                        reader = self._reader
                        ok = lockstep.wait_blocking(ms, reader.wait_readable, reader.read_pending)
                    else:
                        ok = await lockstep.wait(ms)
                        clock.mark_yielded()
                    if not ok:
                        self._lockstep_engaged = False
            clock.real_time(lockstep is not None and not self._lockstep_engaged and ap.mode == "OFFBOARD", t)
            d = clock.delay(t)      # --speed stays an upper bound in lockstep too
            if d is not None:
                now = time.monotonic()
                if now - self._last_hb_wall > 1.0:
                    self._last_hb_wall = now
                    self.send(self.telemetry.heartbeat())
                self.flush()
                await asyncio.sleep(d)
        self.flush()
