"""Wire benchmark: decode cost per frame, and socket-to-socket latency read from a ``.tlog``.

    .venv/bin/python benchmarks/wire.py [--quick] [--root DIR]

1. Decode: one second of PX4's onboard telemetry mix (SPEC §9 rates: ATTITUDE 100 Hz, ...,
   about 370 frames in 1.4 kB datagrams) fed to the companion's ``MavlinkCodec``: µs per frame,
   unsigned and signed, every frame decoded and (where the codec has it) with the ``wanted``
   fast path decoding only what the companion reads. ``--root`` runs the same code against
   another checkout (e.g. the tree before a change) for a before/after figure.
2. Latency (only with the ``mavwire`` transport): a vehicle socket sends LOCAL_POSITION_NED at
   50 Hz; the companion's transport answers each with SET_ATTITUDE_TARGET; a ``.tlog`` records
   both. Socket-to-socket latency = tlog tx stamp - tlog rx stamp (the kernel's arrival time),
   beside the latency from the handler's call, which hides the wait in the socket.
"""

from __future__ import annotations

import argparse
import asyncio
import socket
import statistics
import sys
import tempfile
import time
from pathlib import Path

RATES_HZ = {"attitude": 100, "attitude_quaternion": 50, "highres_imu": 50,
            "global_position_int": 50, "local_position_ned": 30, "odometry": 30,
            "attitude_target": 10, "position_target_local_ned": 10, "vfr_hud": 10,
            "timesync": 10, "extended_sys_state": 5, "sys_status": 5, "heartbeat": 1}


def _messages(M):
    q = [1.0, 0.0, 0.0, 0.0]
    return {
        "attitude": lambda i: M.MAVLink_attitude_message(i, 0.01, 0.02, 0.3, 0.0, 0.0, 0.0),
        "attitude_quaternion": lambda i: M.MAVLink_attitude_quaternion_message(
            i, 1.0, 0.001, 0.002, 0.003, 0.0, 0.0, 0.0),
        "highres_imu": lambda i: M.MAVLink_highres_imu_message(
            i * 1000, 0.1, 0.1, -9.8, 0, 0, 0, 0.2, 0.0, 0.4, 1013.0, 0, 0, 20.0, 0xFFFF),
        "global_position_int": lambda i: M.MAVLink_global_position_int_message(
            i, 473977420, 85455940, 488000, 10000, 1, 2, 3, 9000),
        "local_position_ned": lambda i: M.MAVLink_local_position_ned_message(
            i, 1.0, 2.0, -10.0, 0.1, 0.2, 0.0),
        "odometry": lambda i: M.MAVLink_odometry_message(
            i * 1000, 1, 8, 1.0, 2.0, -10.0, q, 0.1, 0.2, 0.0, 0, 0, 0, [0.0] * 21, [0.0] * 21,
            0, 0, 100),
        "attitude_target": lambda i: M.MAVLink_attitude_target_message(i, 7, q, 0, 0, 0, 0.49),
        "position_target_local_ned": lambda i: M.MAVLink_position_target_local_ned_message(
            i, 1, 0, 1, 2, -10, 0, 0, 0, 0, 0, 0, 0, 0),
        "vfr_hud": lambda i: M.MAVLink_vfr_hud_message(3.0, 3.0, 90, 49, 488.0, 0.0),
        "timesync": lambda i: M.MAVLink_timesync_message(0, i * 1000),
        "extended_sys_state": lambda i: M.MAVLink_extended_sys_state_message(0, 2),
        "sys_status": lambda i: M.MAVLink_sys_status_message(
            0, 0, 0, 500, 12000, -1, -1, 0, 0, 0, 0, 0, 0),
        "heartbeat": lambda i: M.MAVLink_heartbeat_message(2, 12, 0x81, 6 << 16, 4, 3),
    }


def sender(M, key=None):
    """The vehicle's pymavlink packer (signing with ``key`` if given)."""
    mav = M.MAVLink(None, 1, 1)
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.timestamp = int((time.time() - 1420070400) * 100_000)
    return mav


def telemetry_second(M, mav):
    """Datagrams (<= 1.4 kB) of one second of the onboard mix, in time order."""
    build = _messages(M)
    events = sorted((k / rate, name) for name, rate in RATES_HZ.items() for k in range(rate))
    datagrams, cur, n = [], b"", 0
    for i, (_t, name) in enumerate(events):
        frame = build[name](i).pack(mav)
        mav.seq = (mav.seq + 1) & 0xFF
        if len(cur) + len(frame) > 1400:
            datagrams.append(cur)
            cur = b""
        cur += frame
        n += 1
    datagrams.append(cur)
    return datagrams, n


def decode_us_per_frame(MavlinkCodec, M, signing, wanted, seconds: int) -> tuple[float, int]:
    key = signing.key if signing is not None else None
    mav = sender(M, key)
    rounds = [telemetry_second(M, mav) for _ in range(seconds)]
    codec = MavlinkCodec(245, 191, signing)
    if wanted is not None:
        codec.wanted = wanted
    n = sum(k for _, k in rounds)
    decoded = 0
    t0 = time.process_time()        # CPU time: less noise from the other processes here
    for datagrams, _ in rounds:
        for d in datagrams:
            decoded += len(codec.feed(d))
    dt = time.process_time() - t0
    if codec.dropped:
        raise RuntimeError(f"frames dropped in the benchmark: {dict(codec.dropped)}")
    return dt / n * 1e6, decoded


async def latency(quick: bool) -> dict:
    from pymavlink.dialects.v20 import common as M

    from companion.mavlink_io.tlog import TlogWriter
    from companion.mavlink_io.transport import MavlinkTransport

    n = 100 if quick else 500
    tmp = Path(tempfile.mkdtemp())
    tlog = TlogWriter(tmp / "bench.tlog")
    link = await MavlinkTransport.open("udpin://127.0.0.1:0", 245, 191)
    link.add_frame_observer(tlog.observe)
    handler_gap_us = []

    def on_pose(msg, kernel_ns, mono):
        if msg.get_msgId() == M.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
            handler_t = time.monotonic()
            link.send(M.MAVLink_set_attitude_target_message(
                msg.time_boot_ms, 1, 1, 7, [1.0, 0.0, 0.0, 0.0], 0, 0, 0, 0.5))
            handler_gap_us.append((handler_t - mono) * 1e6)

    link.set_timed_message_handler(on_pose)
    vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    vehicle.bind(("127.0.0.1", 0))
    mav = M.MAVLink(None, 1, 1)
    try:
        for i in range(n):
            frame = M.MAVLink_local_position_ned_message(i, 1, 2, -10, 0, 0, 0).pack(mav)
            mav.seq = (mav.seq + 1) & 0xFF
            vehicle.sendto(frame, link.local_address)
            await asyncio.sleep(0.02)
        await asyncio.sleep(0.1)
    finally:
        link.close()
        tlog.close()
        vehicle.close()
    data = (tmp / "bench.tlog").read_bytes()
    pos, rx_t, lat_us = 0, None, []
    while pos < len(data):
        stamp = int.from_bytes(data[pos:pos + 8], "big") * 1e-6
        plen = data[pos + 9]
        flen = 12 + plen + (13 if data[pos + 10] & 1 else 0)
        msg_id = int.from_bytes(data[pos + 15:pos + 18], "little")
        if msg_id == M.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
            rx_t = stamp
        elif msg_id == M.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET and rx_t is not None:
            lat_us.append((stamp - rx_t) * 1e6)
            rx_t = None
        pos += 8 + flen
    return {"poses": n, "answered": len(lat_us), "socket_to_socket_us": lat_us,
            "arrival_to_handler_us": handler_gap_us}


def _pct(xs, p):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(p / 100 * (len(xs) - 1))))]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="shorter runs")
    p.add_argument("--root", default=str(Path(__file__).resolve().parents[1]),
                   help="checkout whose companion codec is measured")
    args = p.parse_args()
    sys.path.insert(0, args.root)
    from pymavlink.dialects.v20 import common as M

    from companion.mavlink_io.codec import MavlinkCodec
    from companion.mavlink_io.signing import SigningConfig

    seconds = 5 if args.quick else 20
    key = bytes(range(32))
    wanted = frozenset({M.MAVLINK_MSG_ID_HEARTBEAT, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
                        M.MAVLINK_MSG_ID_ODOMETRY, M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION,
                        M.MAVLINK_MSG_ID_COMMAND_ACK, M.MAVLINK_MSG_ID_STATUSTEXT,
                        M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, M.MAVLINK_MSG_ID_HOME_POSITION,
                        M.MAVLINK_MSG_ID_PARAM_VALUE, M.MAVLINK_MSG_ID_ATTITUDE_TARGET})
    fast = "wanted" in MavlinkCodec.__init__.__code__.co_varnames
    print(f"codec from {args.root} ({'with' if fast else 'without'} the wanted fast path)")
    for label, signing in (("unsigned", None), ("signed", SigningConfig(key, persist=False)
                                                if fast else SigningConfig(key))):
        for mode in ("all decoded", "wanted only") if fast else ("all decoded",):
            best = min(decode_us_per_frame(MavlinkCodec, M, signing,
                                           wanted if mode == "wanted only" else None, seconds)
                       for _ in range(7))
            print(f"decode {label:8s} {mode:11s}: {best[0]:6.2f} us CPU/frame, best of 7 "
                  f"({best[1] // seconds} of {sum(RATES_HZ.values())} frames/s decoded)")
    if fast:
        res = asyncio.run(latency(args.quick))
        s2s, gap = res["socket_to_socket_us"], res["arrival_to_handler_us"]
        print(f"latency: {res['answered']}/{res['poses']} poses answered; socket-to-socket "
              f"(.tlog, kernel arrival -> setpoint sent) p50 {statistics.median(s2s):.0f} us, "
              f"p99 {_pct(s2s, 99):.0f} us, max {max(s2s):.0f} us; arrival -> handler p50 "
              f"{statistics.median(gap):.0f} us, p99 {_pct(gap, 99):.0f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
