"""Benchmarks of the stub (``sitl-stub --bench``, ``benchmarks/sitl.py``); figures, no asserts.

- raw ``mj_step`` rate of the model, and the full flight stack's steps per second;
- hover hold (offboard at the hover thrust, 10 s) and a 10 degree roll step (10-90 % rise,
  overshoot, 5 % settling) of the PX4-like inner loop;
- real-time factor with no client (telemetry at 50 Hz, vehicle hovering, ``speed = inf``);
- real-time factor in lockstep with a client process answering every pose with one
  SET_ATTITUDE_TARGET, the stub's CPU per pose, and the telemetry rate error (sim time from
  ``time_boot_ms``);
- wall-clock telemetry rate error at ``--speed 20``.
"""

from __future__ import annotations

import asyncio
import math
import resource
import socket
import subprocess
import sys
import time

import mujoco

from sitl_stub.autopilot import AttitudeSetpoint, Mode
from sitl_stub.config import SimConfig, load_sim_config
from mavwire.frames import euler_from_quat, quat_from_euler
from sitl_stub.sim import Simulation

__all__ = ["roll_step_response", "hover_hold", "raw_step_rate", "stack_step_rate", "run_all",
           "attitude_time_constant", "airframe_table", "format_airframe_table"]


def _hovering(cfg: SimConfig, alt: float = 3.0) -> Simulation:
    sim = Simulation(cfg)
    ap = sim.autopilot
    ap.arm(True, False, sim.time_s, sim.state)
    ap.takeoff_alt_param = alt
    ap.takeoff(math.nan, sim.time_s, sim.state)
    sim.run_steps(int(8.0 / sim.dt))
    level = AttitudeSetpoint(quat_from_euler(0.0, 0.0, 0.0), None, sim.hover)
    for _ in range(5):
        ap.offer_setpoint(level, sim.time_s)
        sim.run_steps(5)
    ap.set_mode(Mode.OFFBOARD, sim.time_s, sim.state)
    return sim


def hover_hold(cfg: SimConfig | None = None, seconds: float = 10.0) -> float:
    """Max altitude deviation (m) over ``seconds`` of offboard level attitude at hover thrust."""
    sim = _hovering(cfg or SimConfig())
    ap = sim.autopilot
    level = AttitudeSetpoint(quat_from_euler(0.0, 0.0, 0.0), None, sim.hover)
    z0 = sim.state[0][2]
    dev = 0.0
    for _ in range(int(seconds * 50)):
        ap.offer_setpoint(level, sim.time_s)
        sim.run_steps(sim.pos_div)
        dev = max(dev, abs(sim.state[0][2] - z0))
    return dev


def roll_step_response(cfg: SimConfig | None = None, step_deg: float = 10.0,
                       seconds: float = 2.0) -> dict:
    """Roll step from level hover: rise (10-90 %), overshoot (%), settling (5 %), final (deg)."""
    sim = _hovering(cfg or SimConfig())
    ap = sim.autopilot
    sp = AttitudeSetpoint(quat_from_euler(math.radians(step_deg), 0.0, 0.0), None,
                          sim.hover / math.cos(math.radians(step_deg)))
    t0 = sim.time_s
    ts, rolls = [], []
    for _ in range(int(seconds / sim.dt)):
        ap.offer_setpoint(sp, sim.time_s)
        sim.run_steps(1)
        ts.append(sim.time_s - t0)
        rolls.append(math.degrees(euler_from_quat(sim.state[2])[0]))
    t10 = next(t for t, r in zip(ts, rolls) if r >= 0.1 * step_deg)
    t90 = next(t for t, r in zip(ts, rolls) if r >= 0.9 * step_deg)
    settle = 0.0
    for t, r in zip(ts, rolls):
        if abs(r - step_deg) > 0.05 * step_deg:
            settle = t
    return {"rise_time_s": t90 - t10, "overshoot_pct": max(0.0, (max(rolls) - step_deg) / step_deg * 100),
            "settling_time_s": settle, "final_deg": rolls[-1]}


def attitude_time_constant(cfg: SimConfig | None = None, step_deg: float = 10.0) -> float:
    """Attitude time constant (s): time to 63.2 % of a ``step_deg`` roll step from hover."""
    sim = _hovering(cfg or SimConfig())
    ap = sim.autopilot
    sp = AttitudeSetpoint(quat_from_euler(math.radians(step_deg), 0.0, 0.0), None,
                          sim.hover / math.cos(math.radians(step_deg)))
    t0 = sim.time_s
    for _ in range(int(1.0 / sim.dt)):
        ap.offer_setpoint(sp, sim.time_s)
        sim.run_steps(1)
        if math.degrees(euler_from_quat(sim.state[2])[0]) >= 0.632 * step_deg:
            return sim.time_s - t0
    return math.inf


def airframe_table(names=None) -> list:
    """One row per shipped airframe: name, mass (kg), hover thrust, measured attitude time
    constant (s), rotor time constant (s), linear drag (N/(m/s)), description."""
    from sitl_stub.airframes import airframe_names, load_airframe
    from sitl_stub.config import load_sim_config
    rows = []
    for name in names or airframe_names():
        cfg = load_sim_config(airframe=name)
        v = cfg.vehicle
        rows.append({"name": name, "mass_kg": v.mass_kg,
                     "hover_thrust": Simulation(cfg).hover,
                     "tau_att_s": attitude_time_constant(cfg), "tau_rotor_s": v.motor_tau_s,
                     "drag_linear": v.drag_linear,
                     "description": load_airframe(name).description})
    return rows


def format_airframe_table(rows) -> str:
    """The airframe rows as a fixed-width text table."""
    lines = [f"{'airframe':12s} {'mass kg':>7s} {'hover':>6s} {'tau_att s':>9s} "
             f"{'tau_rotor s':>11s} {'drag N/(m/s)':>12s}  description"]
    for r in rows:
        lines.append(f"{r['name']:12s} {r['mass_kg']:7.2f} {r['hover_thrust']:6.3f} "
                     f"{r['tau_att_s']:9.3f} {r['tau_rotor_s']:11.3f} {r['drag_linear']:12.2f}  "
                     f"{r['description']}")
    return "\n".join(lines)


def raw_step_rate(cfg: SimConfig | None = None, steps: int = 200_000) -> float:
    """mj_step calls per second of the bare model (motors at hover, batched)."""
    sim = Simulation(cfg or SimConfig())
    m, d = sim.dyn.model, sim.dyn.data
    d.ctrl[:] = sim.hover
    t = time.perf_counter()
    mujoco.mj_step(m, d, nstep=steps)
    return steps / (time.perf_counter() - t)


def stack_step_rate(cfg: SimConfig | None = None, seconds: float = 20.0) -> float:
    """Physics + rate loop + attitude + position/autopilot steps per second, hovering."""
    sim = _hovering(cfg or SimConfig())
    n = int(seconds / sim.dt)
    t = time.perf_counter()
    sim.autopilot.set_mode(Mode.LOITER, sim.time_s, sim.state)
    sim.run_steps(n)
    return n / (time.perf_counter() - t)


async def _rtf_no_client(sim_seconds: float) -> dict:
    from sitl_stub.server import StubServer
    cfg = SimConfig()
    stub = StubServer(cfg, bind_port=0, remote=("127.0.0.1", 9), speed=float("inf"))
    ap = stub.sim.autopilot
    ap.arm(True, False, 0.0, stub.sim.state)
    ap.takeoff(math.nan, 0.0, stub.sim.state)
    async with stub:
        await stub.wait_until(lambda s: s.time_s > 5.0, 60)
        t_sim0, c0, w0 = stub.time_s, stub.streams.sent["local_position_ned"], time.perf_counter()
        await stub.wait_until(lambda s: s.time_s > t_sim0 + sim_seconds, 600, poll_s=0.02)
        t_sim1, c1, w1 = stub.time_s, stub.streams.sent["local_position_ned"], time.perf_counter()
    rate = (c1 - c0) / (t_sim1 - t_sim0)
    return {"rtf": (t_sim1 - t_sim0) / (w1 - w0), "pose_rate_hz": rate,
            "rate_error_pct": abs(rate - 50.0) / 50.0 * 100, "mode": stub.mode}


_CLIENT = r"""
import socket, sys, time
from pymavlink.dialects.v20 import common as M
port, seconds, out_port = int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", out_port))
s.settimeout(2.0)
mav = M.MAVLink(None, 255, 190); rx = M.MAVLink(None)
dst = ("127.0.0.1", port)
def send(m):
    s.sendto(m.pack(mav), dst); mav.seq = (mav.seq + 1) & 255
send(mav.heartbeat_encode(6, 8, 0, 0, 0))
n = 0; t0 = None; stamps = []
while True:
    try:
        data, _ = s.recvfrom(65536)
    except socket.timeout:
        break
    for m in rx.parse_buffer(data) or []:
        if m.get_type() != "LOCAL_POSITION_NED":
            continue
        n += 1
        thrust = min(0.9, max(0.1, 0.4905 + 0.15 * (m.z + 2.0) + 0.1 * m.vz))
        send(mav.set_attitude_target_encode(m.time_boot_ms, 1, 1, 7, [1, 0, 0, 0], 0, 0, 0, thrust))
        if n == 20:
            send(mav.command_long_encode(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0))
            send(mav.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
        if n == 50:
            t0 = time.perf_counter()
        if t0 is not None:
            stamps.append(m.time_boot_ms)
        if t0 is not None and (stamps[-1] - stamps[0]) / 1000.0 >= seconds:
            wall = time.perf_counter() - t0
            span = (stamps[-1] - stamps[0]) / 1000.0
            print(f"{span} {wall} {len(stamps) - 1}")
            sys.exit(0)
print("timeout")
"""


def _process_cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


async def _rtf_lockstep(sim_seconds: float) -> dict:
    """The stub as ``sitl-stub`` runs it (``exclusive_loop``: blocking lockstep waits), in this
    process; its CPU per answered pose from the 50th setpoint on (the client is another
    process)."""
    from sitl_stub.server import StubServer
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    cport = probe.getsockname()[1]
    probe.close()
    async with StubServer(SimConfig(), bind_port=0, remote=("127.0.0.1", cport),
                          speed=float("inf"), lockstep=True, exclusive_loop=True) as stub:
        proc = await asyncio.create_subprocess_exec(
            sys.executable, "-c", _CLIENT, str(stub.port), str(sim_seconds), str(cport),
            stdout=subprocess.PIPE)
        await stub.wait_until(lambda s: s.setpoints_received >= 50, 60, poll_s=0.001)
        cpu0, n0 = _process_cpu_s(), stub.setpoints_received
        out, _ = await proc.communicate()
        cpu1, n1 = _process_cpu_s(), stub.setpoints_received
        counters = stub.counters
    parts = out.decode().split()
    if len(parts) != 3:
        return {"error": out.decode().strip() or "client failed"}
    span, wall, n = float(parts[0]), float(parts[1]), int(parts[2])
    rate = n / span
    return {"rtf": span / wall, "pose_rate_hz": rate, "rate_error_pct": abs(rate - 50.0) / 50 * 100,
            "stub_cpu_us_per_pose": (cpu1 - cpu0) / max(1, n1 - n0) * 1e6,
            "lockstep_waits": counters.get("lockstep_waits"),
            "lockstep_timeouts": counters.get("lockstep_timeouts"), "setpoints": counters["setpoints"]}


async def _wall_rate(speed: float, wall_seconds: float) -> dict:
    from sitl_stub.server import StubServer
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.setblocking(False)
    rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    async with StubServer(SimConfig(), bind_port=0, remote=rx.getsockname(), speed=speed) as stub:
        await asyncio.sleep(0.5)
        c0, w0, s0 = stub.streams.sent["local_position_ned"], time.perf_counter(), stub.time_s
        await asyncio.sleep(wall_seconds)
        c1, w1, s1 = stub.streams.sent["local_position_ned"], time.perf_counter(), stub.time_s
    rx.close()
    wall_rate = (c1 - c0) / (w1 - w0)
    return {"speed_achieved": (s1 - s0) / (w1 - w0), "wall_rate_hz": wall_rate,
            "rate_error_pct": abs(wall_rate - 50.0 * speed) / (50.0 * speed) * 100}


def run_all(quick: bool = False, out=print) -> dict:
    """Run every benchmark and print the figures; returns them."""
    res = {}
    res["raw_mj_step_per_s"] = raw_step_rate(steps=50_000 if quick else 300_000)
    out(f"raw mj_step rate:           {res['raw_mj_step_per_s']:,.0f} steps/s")
    res["stack_step_per_s"] = stack_step_rate(seconds=5.0 if quick else 20.0)
    out(f"flight stack + physics:     {res['stack_step_per_s']:,.0f} steps/s "
        f"(= {res['stack_step_per_s'] / 250:.0f}x real time at 250 Hz, no I/O)")
    res["hover_dev_m"] = hover_hold()
    out(f"hover hold (10 s, offboard at hover thrust): max |dz| = {res['hover_dev_m'] * 100:.2f} cm")
    r = roll_step_response()
    res["roll_step"] = r
    out(f"10 deg roll step: rise (10-90%) {r['rise_time_s'] * 1000:.0f} ms, overshoot "
        f"{r['overshoot_pct']:.1f} %, settling (5%) {r['settling_time_s'] * 1000:.0f} ms, "
        f"final {r['final_deg']:.2f} deg")
    rows = airframe_table()
    res["airframes"] = rows
    for r in rows:
        r["hover_dev_m"] = hover_hold(load_sim_config(airframe=r["name"]))
    out(format_airframe_table(rows))
    out("hover hold per airframe (10 s at its hover thrust): "
        + ", ".join(f"{r['name']} {r['hover_dev_m'] * 100:.2f} cm" for r in rows))
    a = asyncio.run(_rtf_no_client(20.0 if quick else 60.0))
    res["no_client"] = a
    out(f"RTF no client (telemetry 50 Hz, hovering): {a['rtf']:.0f}x, pose rate "
        f"{a['pose_rate_hz']:.3f} Hz sim (error {a['rate_error_pct']:.3f} %)")
    b = asyncio.run(_rtf_lockstep(10.0 if quick else 30.0))
    res["lockstep"] = b
    if "error" in b:
        out(f"RTF lockstep with client: failed ({b['error']})")
    else:
        out(f"RTF lockstep, client answering every pose: {b['rtf']:.1f}x, pose rate "
            f"{b['pose_rate_hz']:.3f} Hz sim (error {b['rate_error_pct']:.3f} %), "
            f"waits {b['lockstep_waits']}, timeouts {b['lockstep_timeouts']} (the last pose's, "
            f"after the client left), stub CPU {b['stub_cpu_us_per_pose']:.0f} us per pose")
    for speed in ((20.0,) if quick else (1.0, 20.0)):
        c = asyncio.run(_wall_rate(speed, 2.0 if quick else 5.0))
        res[f"wall_rate_speed_{speed:g}"] = c
        out(f"--speed {speed:g}: achieved {c['speed_achieved']:.3f}x, LOCAL_POSITION_NED "
            f"{c['wall_rate_hz']:.1f} Hz wall (error {c['rate_error_pct']:.2f} %)")
    return res
