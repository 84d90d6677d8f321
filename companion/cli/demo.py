"""`companion demo`: start the SITL stub (lockstep), fly the default scenario, report.

Everything runs on this machine: ``sitl-stub --lockstep`` on a free loopback port and
``companion run`` against it, as separate processes. The flight log, ``report.json`` and the
figures go to the folder printed at the end (``--out``, default ``runs/demo-<UTC time>``).
"""

from __future__ import annotations

import argparse
from datetime import datetime, timezone
from pathlib import Path

from companion.errors import InputError
from testkit.launch import fly_scenario
from companion.scenario import builtin_path, load_scenario


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", metavar="FILE", help="scenario YAML (default: the built-in default scenario)")
    parser.add_argument("--out", metavar="DIR", help="output folder (default runs/demo-<UTC time>)")
    parser.add_argument("--backend", choices=("pymavlink", "mavsdk"), default="pymavlink")
    parser.add_argument("--speed", type=float, help="stub speed cap, x real time (default 50; 1 with --live)")
    parser.add_argument("--duration", type=float, metavar="S", help="survey time override (vehicle seconds)")
    parser.add_argument("--live", action="store_true", help="serve the flight to Foxglove while it flies (companion on "
                        "--live-port, the stub's truth on the next port)")
    parser.add_argument("--live-port", type=int, default=8765, metavar="PORT", help="companion's live port (default 8765)")


def main(args: argparse.Namespace) -> int:
    scenario = Path(args.scenario) if args.scenario else builtin_path("scenarios", "default.yaml")
    load_scenario(scenario)  # refuse a bad scenario here, before any process starts
    speed = args.speed if args.speed is not None else (1.0 if args.live else 50.0)
    if not speed > 0:
        raise InputError(f"--speed must be positive, got {speed}")
    extra, stub_extra = [], []
    if args.live:
        from companion.live.server import DEFAULT_HOST, check_bind

        check_bind(DEFAULT_HOST, args.live_port)
        check_bind(DEFAULT_HOST, args.live_port + 1)
        extra = ["--live", "--live-port", str(args.live_port)]
        stub_extra = ["--live", "--live-port", str(args.live_port + 1)]
        print(f"demo: live view: Foxglove, open connection, Foxglove WebSocket ws://{DEFAULT_HOST}:{args.live_port} "
              f"(the stub's truth: ws://{DEFAULT_HOST}:{args.live_port + 1}); layout: companion layout > survey.json",
              flush=True)
    if args.duration is not None:
        if not args.duration > 0:
            raise InputError(f"--duration must be positive, got {args.duration}")
        extra += ["--duration", f"{args.duration:g}"]
    stamp = datetime.now(timezone.utc).strftime("%Y%m%d-%H%M%S")
    out = Path(args.out) if args.out else Path("runs") / f"demo-{stamp}"
    print(f"demo: sitl-stub (lockstep, {speed:g}x) + companion run on {scenario.name}; output in {out}", flush=True)
    run = fly_scenario(scenario, out, backend=args.backend, speed=speed, companion_args=extra, stub_args=stub_extra)
    print(run.stdout, end="")
    if run.stderr.strip():
        print(run.stderr.strip())
    figures = sorted(p.name for p in out.glob("*.png"))
    print(f"demo: {'done' if run.returncode == 0 else 'FAILED (exit %d)' % run.returncode} in {run.wall_time_s:.1f} s wall; "
          f"report {out / 'report.json'}, figures {', '.join(figures) or 'none'}")
    return run.returncode
