"""`companion demo`: start the SITL stub (lockstep), fly the default scenario, report.

Everything runs on this machine: ``sitl-stub --lockstep`` on a free loopback port and
``companion run`` against it, as separate processes. The flight log, ``report.json`` and the
figures go to the folder printed at the end (``--out``, default ``runs/demo-<UTC time>``).
``--vehicles N`` (issue 18): N stubs (``--instance-ports``: on PX4 SITL instance ports) and N
``companion run --fleet`` members over Zenoh, one ``vehicle-<k>/`` log each, and the fleet's
``fleet.json`` and ``fleet.png`` (``testkit.fleet_launch``, ``companion.fleet.report``); the
stubs' homes ``--spread`` metres apart (each member's ``home_ned`` matching: a spread launch; 0:
one common home). ``--vehicles N --estimator``: one simulated estimator for the fleet (``companion
map-publish --estimator`` fed every member's log) publishing ``fleet_map.npz``, which every
member flies with ``--map`` (the scenario's companion settings as ``companion.yaml``).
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
    parser.add_argument("--spread", type=float, default=4.0, metavar="M",
                        help="with --vehicles: metres between the stubs' homes, along east (default 4; 0: one common home)")
    parser.add_argument("--estimator", action="store_true",
                        help="close the loop with the simulated estimator (with --vehicles: one for the whole fleet)")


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
    print(f"demo: {args.vehicles} sitl-stubs (lockstep, {speed:g}x, homes {args.spread:g} m apart) + {args.vehicles} "
          f"companions (fleet over Zenoh){' + one fleet estimator' if args.estimator else ''} on {scenario.name}; "
          f"output in {out}", flush=True)
    source, estimator = ["--scenario", str(scenario)], None
    if args.estimator:
        source, estimator = _fleet_estimator(scenario, sc, out)
    run = fly_fleet(args.vehicles, out, source, start=start, bounds=sc.umap.bounds, duration_s=duration, speed=speed,
                    instance_ports=args.instance_ports, spread=args.spread, estimator=estimator)
    report = write_fleet_report(out, recompute=False)
    for line in fleet_lines(report):
        print(line)
    codes = run["exit"]
    ok = all(c == 0 for c in codes.values()) and run.get("estimator", 0) == 0
    if estimator is not None:
        lines = (out / "estimator.out").read_text().strip().splitlines()
        print(f"demo: fleet estimator (exit {run['estimator']}): {lines[-1] if lines else 'no output'}")
    print(f"demo: {'done' if ok else 'FAILED (exits %s)' % codes} in {run['wall_s']:.1f} s wall; "
          f"fleet report {out / 'fleet.json'}, top view {out / 'fleet.png'}")
    return 0 if ok else 1


def _fleet_estimator(scenario: Path, sc, out: Path) -> tuple[list[str], list[str]]:
    """The members' map source and the fleet estimator's arguments: the scenario's map as the
    prior (``prior.npz``, also the first ``fleet_map.npz``), its companion settings as
    ``companion.yaml``."""
    import json

    from companion.maps.grid import GridMap
    from companion.maps.mixture import GaussianMixture
    from companion.maps.publish import grid_npz_bytes, write_atomically
    from companion.scenario import SCENARIO_YAML_LIMITS
    from mavwire.yamlsafe import load_yaml_file

    if isinstance(sc.umap, GaussianMixture):
        grid = sc.umap.discretize(0.2)
    elif isinstance(sc.umap, GridMap):
        grid = sc.umap
    else:
        raise InputError(f"{scenario}: --estimator in a fleet needs a NED map (a Gaussian mixture or a grid)")
    out.mkdir(parents=True, exist_ok=True)
    prior, fleet_map, config = out / "prior.npz", out / "fleet_map.npz", out / "companion.yaml"
    for path in (prior, fleet_map):
        write_atomically(path, grid_npz_bytes(grid))
    data, _ = load_yaml_file(scenario, str(scenario), SCENARIO_YAML_LIMITS, InputError, empty_ok=False, kind="scenario")
    config.write_text(json.dumps(data.get("companion") or {}))  # JSON is YAML
    c = sc.config
    estimator = ["--from", str(prior), "--to", str(fleet_map), "--period", f"{c.mission.estimator_period_s:g}",
                 "--radius", f"{c.planner.sensor_radius_m:g}", "--idle-exit", "5"]
    return ["--map", str(fleet_map), "--config", str(config)], estimator


def main(args: argparse.Namespace) -> int:
    scenario = Path(args.scenario) if args.scenario else builtin_path("scenarios", "default.yaml")
    load_scenario(scenario)  # refuse a bad scenario here, before any process starts
    if args.speed is not None and not args.speed > 0:
        raise InputError(f"--speed must be positive, got {args.speed}")
    if not 1 <= args.vehicles <= 16:
        raise InputError(f"--vehicles must be from 1 to 16, got {args.vehicles}")
    if not (abs(args.spread) <= 1000.0):  # also refuses NaN
        raise InputError(f"--spread must be metres within +-1000, got {args.spread}")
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
    if args.estimator and args.vehicles == 1:
        extra.append("--estimator")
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
