"""`companion demo`: start the SITL stub (lockstep), fly the default scenario, report.

Everything runs on this machine: ``sitl-stub --lockstep`` on a free loopback port and
``companion run`` against it, as separate processes. The flight log, ``report.json`` and the
figures go to the folder printed at the end (``--out``, default ``runs/demo-<UTC time>``).
``--vehicles N`` (issue 18): N stubs (``--instance-ports``: on PX4 SITL instance ports) and N
``companion run --fleet`` members over Zenoh, one ``vehicle-<k>/`` log each, and the fleet's
``fleet.json`` and ``fleet.png`` (``testkit.fleet_launch``, ``companion.fleet.report``).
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
    parser.add_argument("--speed", type=float, help="stub speed cap, x real time (default 50; 1 with --live; 5 with --vehicles)")
    parser.add_argument("--duration", type=float, metavar="S", help="survey time override (vehicle seconds)")
    parser.add_argument("--live", action="store_true", help="serve the flight to Foxglove while it flies (companion on "
                        "--live-port, the stub's truth on the next port)")
    parser.add_argument("--live-port", type=int, default=8765, metavar="PORT", help="companion's live port (default 8765)")
    parser.add_argument("--vehicles", type=int, default=1, help="fleet size (default 1: a single vehicle, no fleet)")
    parser.add_argument("--instance-ports", action="store_true", help="with --vehicles: stubs on PX4 SITL instance ports 14580+I / 14540+I")


def _fleet(args, scenario: Path, out: Path) -> int:
    from companion.cli.report import fleet_lines
    from companion.fleet.report import write_fleet_report
    from testkit.fleet_launch import fly_fleet

    sc = load_scenario(scenario)
    if sc.umap is None:
        raise InputError(f"{scenario}: a fleet demo needs a scenario with a map")
    start = sc.start if sc.start is not None else (0.0, 0.0)
    duration = args.duration if args.duration is not None else sc.config.mission.duration_s
    speed = 5.0 if args.speed is None else args.speed
    print(f"demo: {args.vehicles} sitl-stubs (lockstep, {speed:g}x) + {args.vehicles} companions (fleet over Zenoh) "
          f"on {scenario.name}; output in {out}", flush=True)
    run = fly_fleet(args.vehicles, out, ["--scenario", str(scenario)], start=start, bounds=sc.umap.bounds,
                    duration_s=duration, speed=speed, instance_ports=args.instance_ports)
    report = write_fleet_report(out, recompute=False)
    for line in fleet_lines(report):
        print(line)
    codes = run["exit"]
    ok = all(c == 0 for c in codes.values())
    print(f"demo: {'done' if ok else 'FAILED (exits %s)' % codes} in {run['wall_s']:.1f} s wall; "
          f"fleet report {out / 'fleet.json'}, top view {out / 'fleet.png'}")
    return 0 if ok else 1


def main(args: argparse.Namespace) -> int:
    scenario = Path(args.scenario) if args.scenario else builtin_path("scenarios", "default.yaml")
    load_scenario(scenario)  # refuse a bad scenario here, before any process starts
    if args.speed is not None and not args.speed > 0:
        raise InputError(f"--speed must be positive, got {args.speed}")
    if not 1 <= args.vehicles <= 16:
        raise InputError(f"--vehicles must be from 1 to 16, got {args.vehicles}")
    if args.live and args.vehicles > 1:
        raise InputError("--live serves one vehicle: use --vehicles 1, or fly each member with companion run --fleet F --live")
    speed = args.speed if args.speed is not None else (1.0 if args.live else 50.0)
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
    if args.vehicles > 1:
        return _fleet(args, scenario, out)
    print(f"demo: sitl-stub (lockstep, {speed:g}x) + companion run on {scenario.name}; output in {out}", flush=True)
    run = fly_scenario(scenario, out, backend=args.backend, speed=speed, companion_args=extra, stub_args=stub_extra)
    print(run.stdout, end="")
    if run.stderr.strip():
        print(run.stderr.strip())
    figures = sorted(p.name for p in out.glob("*.png"))
    print(f"demo: {'done' if run.returncode == 0 else 'FAILED (exit %d)' % run.returncode} in {run.wall_time_s:.1f} s wall; "
          f"report {out / 'report.json'}, figures {', '.join(figures) or 'none'}")
    return run.returncode
