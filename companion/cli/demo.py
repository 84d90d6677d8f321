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
    parser.add_argument("--speed", type=float, default=50.0, help="stub speed cap, x real time (default 50)")
    parser.add_argument("--duration", type=float, metavar="S", help="survey time override (vehicle seconds)")


def main(args: argparse.Namespace) -> int:
    scenario = Path(args.scenario) if args.scenario else builtin_path("scenarios", "default.yaml")
    load_scenario(scenario)  # refuse a bad scenario here, before any process starts
    if not args.speed > 0:
        raise InputError(f"--speed must be positive, got {args.speed}")
    extra = []
    if args.duration is not None:
        if not args.duration > 0:
            raise InputError(f"--duration must be positive, got {args.duration}")
        extra = ["--duration", f"{args.duration:g}"]
    stamp = datetime.now(timezone.utc).strftime("%Y%m%d-%H%M%S")
    out = Path(args.out) if args.out else Path("runs") / f"demo-{stamp}"
    print(f"demo: sitl-stub (lockstep, {args.speed:g}x) + companion run on {scenario.name}; output in {out}", flush=True)
    run = fly_scenario(scenario, out, backend=args.backend, speed=args.speed, companion_args=extra)
    print(run.stdout, end="")
    if run.stderr.strip():
        print(run.stderr.strip())
    figures = sorted(p.name for p in out.glob("*.png"))
    print(f"demo: {'done' if run.returncode == 0 else 'FAILED (exit %d)' % run.returncode} in {run.wall_time_s:.1f} s wall; "
          f"report {out / 'report.json'}, figures {', '.join(figures) or 'none'}")
    return run.returncode
