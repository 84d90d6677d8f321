"""``sitl-stub``: run the MuJoCo PX4-like vehicle as a MAVLink endpoint (or its benchmark).

    sitl-stub [--url URL] [--instance I] [--speed N] [--lockstep] [--config FILE]
              [--airframe NAME | --vehicle FILE] [--wind N,E[,D]] [--gusts SIGMA] [--home-offset N,E]
              [--log FILE] [--tlog FILE] [--signing-key FILE] [--duration S] [--bench [--quick]]
              [--px4-compat-report]
    sitl-stub --list-airframes

Defaults are PX4 SITL instance I: bind UDP 14580+I, send to 127.0.0.1:14540+I, system id 1+I.
``--speed inf`` runs as fast as possible.  Exit 0 on success (SIGINT/SIGTERM stop cleanly and
write the log), 2 on bad input with one line on stderr.
"""

from __future__ import annotations

import argparse
import asyncio
import math
import signal
import sys

from mavwire.errors import InputError

__all__ = ["main", "build_parser"]


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one clear line, exit 2
        self.exit(2, f"sitl-stub: error: {message}\n")


def _speed(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--speed must be a number or inf, got {text!r}") from None
    if not (value > 0.0) or math.isnan(value):
        raise argparse.ArgumentTypeError(f"--speed must be positive, got {text!r}")
    return value


def _instance(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--instance must be an integer, got {text!r}") from None
    if not 0 <= value <= 200:
        raise argparse.ArgumentTypeError(f"--instance must be within 0..200, got {value}")
    return value


def _duration(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--duration must be seconds, got {text!r}") from None
    if not (value > 0.0) or not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"--duration must be positive, got {text!r}")
    return value


def _wind(text: str) -> tuple:
    parts = text.split(",")
    try:
        values = [float(v) for v in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--wind must be N,E[,D] in m/s, got {text!r}") from None
    if len(values) not in (2, 3) or not all(math.isfinite(v) and abs(v) <= 100.0 for v in values):
        raise argparse.ArgumentTypeError(f"--wind must be N,E[,D], finite, within +-100 m/s, "
                                         f"got {text!r}")
    return tuple(values + [0.0] * (3 - len(values)))


def _home_offset(text: str) -> tuple:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 2 or not all(abs(v) <= 1e5 for v in values):  # also refuses NaN
        raise argparse.ArgumentTypeError(f"--home-offset must be N,E in metres (within +-100 km), got {text!r}")
    return values


def _gusts(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--gusts must be a sigma in m/s, got {text!r}") from None
    if not 0.0 <= value <= 30.0:
        raise argparse.ArgumentTypeError(f"--gusts must be within 0..30 m/s, got {text!r}")
    return value


def _airframe_epilog() -> str:
    from sitl_stub.airframes import DEFAULT_AIRFRAME, airframe_names, load_airframe
    lines = ["airframes (--airframe NAME; figures: --list-airframes):"]
    for name in airframe_names():
        mark = " (default)" if name == DEFAULT_AIRFRAME else ""
        lines.append(f"  {name:12s} {load_airframe(name).description}{mark}")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="sitl-stub", description="MuJoCo quadrotor with a PX4-like inner loop, "
                                              "speaking MAVLink like PX4 SITL.",
                epilog=_airframe_epilog(), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--url", help="udp://:PORT / udpin://HOST:PORT (listen) or "
                                 "udpout://HOST:PORT (send to); default PX4 SITL ports")
    p.add_argument("--instance", type=_instance, default=0,
                   help="PX4 SITL instance I: ports 14580+I / 14540+I, system id 1+I")
    p.add_argument("--speed", type=_speed, default=1.0, help="x real time (inf = max)")
    p.add_argument("--lockstep", action="store_true",
                   help="each pose waits for the next setpoint while a stream is alive")
    p.add_argument("--config", help="stub YAML (configs/vehicle.yaml); its keys override the "
                                    "airframe's")
    frame = p.add_mutually_exclusive_group()
    frame.add_argument("--airframe", help="a shipped airframe by name (default sih_quadx)")
    frame.add_argument("--vehicle", help="an airframe YAML file (name, description, vehicle, "
                                         "control)")
    p.add_argument("--list-airframes", action="store_true",
                   help="print the airframes (mass, hover thrust, time constants, drag) and exit")
    p.add_argument("--wind", type=_wind, help="steady wind N,E[,D] in m/s (NED)")
    p.add_argument("--gusts", type=_gusts, help="Dryden-like gusts, sigma in m/s per axis")
    p.add_argument("--home-offset", type=_home_offset, metavar="N,E",
                   help="this instance's home N,E metres from the configured home (its local NED origin; "
                        "a multi-vehicle SITL spawns instances apart)")
    p.add_argument("--log", help="ground truth at 100 Hz to FILE (.npz or .csv)")
    p.add_argument("--tlog", help="record every frame sent and accepted to FILE (.tlog, "
                                   "stamped in simulated time)")
    p.add_argument("--signing-key", help="32-byte MAVLink 2 signing key file (hex or raw)")
    p.add_argument("--duration", type=_duration, help="stop after S simulated seconds")
    p.add_argument("--live", action="store_true", help="serve the true pose, attitude, motors and mode to Foxglove (WebSocket)")
    p.add_argument("--live-host", default="127.0.0.1", help="address the live server binds (default 127.0.0.1)")
    p.add_argument("--live-port", type=int, default=8766, help="live server port (default 8766; the companion's is 8765)")
    p.add_argument("--bench", action="store_true", help="run the benchmark and print figures")
    p.add_argument("--quick", action="store_true", help="shorter benchmark")
    p.add_argument("--px4-compat-report", action="store_true",
                   help="print the PX4 messages, streams, modes and parameters the stub has")
    return p


def _wind_text(d) -> str:
    if not any(d.wind_mean_ned) and d.wind_gust_std <= 0.0:
        return ""
    n, e, down = d.wind_mean_ned
    return f", wind {n:g},{e:g},{down:g} m/s NED, gusts sigma {d.wind_gust_std:g} m/s"


async def _serve(args, cfg, key) -> int:
    from sitl_stub.server import StubServer
    stub = StubServer(cfg, url=args.url, instance=args.instance, speed=args.speed,
                      lockstep=args.lockstep, signing_key=key, log_path=args.log,
                      tlog_path=args.tlog,
                      duration_s=args.duration, exclusive_loop=True)
    live = None
    if args.live:
        from sitl_stub.live import LiveSampler, sample_forever
        live = LiveSampler(args.live_host, args.live_port)
        live_task = asyncio.get_running_loop().create_task(sample_forever(live, stub.sim))
        print(f"sitl-stub: live view on ws://{live.host}:{live.port} (Foxglove WebSocket)", flush=True)
    await stub.start()
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    host, _ = stub.bind_addr
    remote = f"{stub.remote[0]}:{stub.remote[1]}" if stub.remote else "-"
    print(f"sitl-stub: {args.vehicle or args.airframe or 'sih_quadx'} (hover thrust "
          f"{stub.sim.hover:.3f}), system {stub.sysid}, listening udp {host}:{stub.port}, "
          f"sending to {remote}, "
          f"speed {args.speed:g}x{', lockstep' if args.lockstep else ''}"
          f"{', signed' if key else ''}{_wind_text(cfg.disturbances)}", flush=True)
    try:
        while not stop.is_set():
            if stub.error is not None:
                raise stub.error
            if stub.finished:
                break
            try:
                await asyncio.wait_for(stop.wait(), 0.05)
            except asyncio.TimeoutError:
                pass
    finally:
        if live is not None:
            live_task.cancel()
            live.stop()
        await stub.stop()
    c = stub.counters
    drops = {k: v for k, v in c.items() if k in (
        "malformed", "unknown_message", "foreign_target", "unsigned", "bad_signature", "replayed",
        "stale_stream",
        "nan_setpoint", "nonunit_quaternion", "bad_setpoint") and v}
    print(f"sitl-stub: stopped at t={stub.time_s:.2f} s, setpoints {c['setpoints']}, "
          f"commands {c['commands']}, dropped {drops or 'none'}"
          f"{', log ' + str(args.log) if args.log else ''}", flush=True)
    return 0


def main(argv=None) -> int:
    """Entry point of the ``sitl-stub`` console script."""
    args = build_parser().parse_args(argv)
    try:
        from sitl_stub.config import load_sim_config
        from mavwire.keys import load_key_file as load_signing_key
        from sitl_stub.urls import resolve_endpoint
        if args.list_airframes:
            from sitl_stub.bench import airframe_table, format_airframe_table
            print(format_airframe_table(airframe_table()))
            return 0
        overrides = {}
        if args.wind is not None:
            overrides["wind_mean_ned"] = list(args.wind)
        if args.gusts is not None:
            overrides["wind_gust_std"] = args.gusts
        cfg = load_sim_config(args.config, airframe=args.airframe, vehicle=args.vehicle,
                              overrides={"disturbances": overrides} if overrides else None)
        if args.home_offset is not None:
            from sitl_stub.config import offset_home
            cfg = offset_home(cfg, *args.home_offset)
        key = load_signing_key(args.signing_key) if args.signing_key else None
        resolve_endpoint(args.url, args.instance)
        if args.live:
            from sitl_stub.live import check_bind
            check_bind(args.live_host, args.live_port)
        if args.log:
            from sitl_stub.groundtruth import GroundTruthLog
            GroundTruthLog(args.log)
        if args.px4_compat_report:
            from sitl_stub.compat_report import compat_rows, format_compat_report
            print(format_compat_report(compat_rows(cfg)))
            return 0
        if args.bench:
            from sitl_stub.bench import run_all
            run_all(quick=args.quick)
            return 0
        return asyncio.run(_serve(args, cfg, key))
    except InputError as exc:
        print(f"sitl-stub: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 0


if __name__ == "__main__":
    sys.exit(main())
