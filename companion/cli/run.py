"""`companion run`: fly a surveillance mission through a MAVLink autopilot.

Everything from outside (URL, config, map or scenario, signing key, start) is read and
validated before the link opens: a bad input exits 2 with one line on stderr and nothing is
sent to the vehicle. During the flight the phases are printed as they happen; at the end the
flight log folder holds ticks, waypoints, events, the raw ``flight.tlog``, ``report.json`` and
the figures, and a summary is printed. Ctrl-C (SIGINT) or SIGTERM lands the vehicle first
(with no autopilot found yet it ends the wait at once). A vehicle already armed or airborne is
refused (exit 2, nothing sent but the stream requests) unless ``--take-over``.
Exit status: 0 when the mission ended landed and disarmed without failsafe or error, 1
otherwise (an envelope failsafe included), 2 on bad input.
"""

from __future__ import annotations

import argparse
import asyncio
import dataclasses
import signal
import sys
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from companion.config import CompanionConfig, from_dict, load_config_dict
from companion.errors import InputError
from companion.logs.flightlog import FlightLog, check_log_dir
from companion.cli.maparg import add_home_argument, is_georeferenced, read_map
from companion.scenario import builtin_path, load_scenario

MAX_DURATION_S = 86_400.0  # the range of mission.duration_s

__all__ = ["add_arguments", "main", "prepare", "fly", "Prepared"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--url", default="udp://:14540", help="MAVLink URL of the autopilot (default udp://:14540, PX4 SITL's offboard port)")
    parser.add_argument("--config", metavar="FILE", help="companion configuration YAML (every key optional)")
    src = parser.add_mutually_exclusive_group()
    src.add_argument("--map", metavar="FILE", help="uncertainty map (YAML mixture, .npy/.npz/.csv grid); default: the built-in map")
    src.add_argument("--scenario", metavar="FILE", help="a scenario YAML (map or fixed waypoints, start, config overrides)")
    parser.add_argument("--start", metavar="N,E", help="(north, east) where the survey starts; default: the scenario's, or where the vehicle is")
    parser.add_argument("--log-dir", metavar="DIR", help="flight log folder (default runs/<name>-<UTC time>)")
    parser.add_argument("--signing-key", metavar="FILE", help="MAVLink 2 signing key file (32 bytes, raw or hex)")
    parser.add_argument("--backend", choices=("pymavlink", "mavsdk"), help="override link.backend of the config")
    parser.add_argument("--duration", type=float, metavar="S", help="override mission.duration_s (vehicle seconds of survey)")
    parser.add_argument("--estimator", action="store_true", help="close the loop with the simulated estimator: new maps from what was flown")
    parser.add_argument("--take-over", action="store_true", help="accept a vehicle that is already armed or airborne (refused by default, exit 2)")
    parser.add_argument("--quiet", action="store_true", help="print only the summary")
    add_home_argument(parser)
    parser.add_argument("--no-mcap", action="store_true", help="do not write flight.mcap (Foxglove) beside ticks.npz")


@dataclass
class Prepared:
    url: str
    config: CompanionConfig
    umap: Any | None
    map_path: Path | None
    waypoints: np.ndarray | None
    start: np.ndarray | None
    log_dir: Path
    name: str
    estimator: bool
    quiet: bool
    take_over: bool = False
    mcap: bool = True
    sensor: Any = None  # the sensor model (issue 15; companion.sensor.build.flight_config)


def _parse_start(text: str) -> np.ndarray:
    parts = text.replace(" ", "").split(",")
    try:
        xy = np.array([float(p) for p in parts])
    except ValueError:
        raise InputError(f"--start: expected N,E (two numbers), got {text!r}") from None
    if xy.shape != (2,) or not np.all(np.isfinite(xy)):
        raise InputError(f"--start: expected N,E (two finite numbers), got {text!r}")
    return xy


def _config_dict(path: str | None) -> dict:
    return {} if path is None else load_config_dict(path)  # bounded YAML, values checked (ConfigError)


def prepare(args: argparse.Namespace) -> Prepared:
    """Read and validate every input; raises ``InputError`` (exit 2) on the first problem."""
    from companion.mavlink_io.urls import parse_url

    parse_url(args.url)  # UrlError (an InputError) names the URL and the problem
    base = _config_dict(args.config)
    umap = waypoints = start = None
    map_path = None
    try:
        if args.scenario:
            sc = load_scenario(args.scenario, base)
            config, umap, waypoints, start, name = sc.config, sc.umap, sc.waypoints, sc.start, sc.name
        else:
            config = from_dict(CompanionConfig, base)
            map_path = Path(args.map) if args.map else builtin_path("maps", "default.yaml")
            umap = read_map(map_path, config.maps, args.home, say=None if args.quiet else print)
            name = map_path.stem
            if is_georeferenced(map_path):
                map_path = None  # placed once from --home; not watched for updates
    except MemoryError:  # e.g. a .npy header claiming a huge array: refuse, never a traceback
        raise InputError(f"{args.scenario or args.map}: map too large to load into memory") from None
    if args.start is not None:
        start = _parse_start(args.start)
    if umap is not None and start is not None:
        b = umap.bounds
        if not (b[0] <= start[0] <= b[1] and b[2] <= start[1] <= b[3]):
            raise InputError(f"--start {start.tolist()} is outside the map bounds {list(b)}")
    if args.duration is not None:
        if not (np.isfinite(args.duration) and 0 < args.duration <= MAX_DURATION_S):
            raise InputError(f"--duration: expected seconds in (0, {MAX_DURATION_S:g}], got {args.duration}")
        config = dataclasses.replace(config, mission=dataclasses.replace(config.mission, duration_s=float(args.duration)))
    if args.backend:
        config = dataclasses.replace(config, link=dataclasses.replace(config.link, backend=args.backend))
    if args.signing_key:
        from companion.mavlink_io.signing import load_key_file

        load_key_file(args.signing_key)  # SigningKeyError names the file and the problem
        config = dataclasses.replace(config, link=dataclasses.replace(config.link, signing_key_file=args.signing_key))
    from companion.sensor.build import flight_config

    try:
        config, sensor, notes = flight_config(config)
    except ValueError as exc:
        raise InputError(f"{args.config or 'config'}: {exc}") from None
    for note in notes if not args.quiet else ():
        print(f"sensor: {note}")
    if args.estimator and umap is None:
        raise InputError("--estimator needs a map (a scenario with fixed waypoints has none)")
    stamp = datetime.now(timezone.utc).strftime("%Y%m%d-%H%M%S")
    log_dir = Path(args.log_dir) if args.log_dir else Path("runs") / f"{name}-{stamp}"
    check_log_dir(log_dir)  # under a file, a link loop, unwritable, no room: one line, exit 2
    return Prepared(args.url, config, umap, map_path, waypoints, start, log_dir, name, args.estimator, args.quiet,
                    args.take_over, not args.no_mcap, sensor)


def _survey(prep: Prepared, log: FlightLog):
    """The one owner of the map, the planner and the coverage (map sources built here)."""
    from companion.mission import Survey

    map_source = estimator = None
    if prep.umap is not None and prep.estimator:
        from companion.maps.sources import EstimatorConfig, SimulatedEstimator

        map_source = estimator = SimulatedEstimator(
            prep.umap, EstimatorConfig(sensor_radius_m=prep.config.planner.sensor_radius_m,
                                       period_s=prep.config.mission.estimator_period_s),
            sensor=None if prep.config.sensor.model == "disc" else prep.sensor)
    elif prep.umap is not None and prep.map_path is not None:
        from companion.maps.sources import FileMapSource

        map_source = FileMapSource(prep.map_path, initial=prep.umap, limits=prep.config.maps)
    m = prep.config.mission
    return Survey(log, prep.config.planner, umap=prep.umap, waypoints=prep.waypoints,
                  start_xy=prep.start, map_source=map_source, estimator=estimator,
                  target_score=m.target_score, buffer=m.planner_buffer,
                  poll_period_s=m.map_poll_period_s, sensor=prep.sensor)


async def _open_vehicle(prep: Prepared, observer):
    """The vehicle of ``link.backend``, with the setpoint guard set to the follower's limits."""
    import math

    from companion.mavlink_io import open_vehicle
    from companion.mavlink_io.setpoint import SetpointLimits

    f = prep.config.follower
    limits = SetpointLimits(f.thrust_min, f.thrust_max, math.radians(f.max_tilt_deg) + 1e-4)
    return await open_vehicle(prep.url, prep.config.link, frame_observer=observer, limits=limits)


async def fly(prep: Prepared, say=None) -> tuple[int, dict]:
    """Connect, fly the mission, write the log and the report; returns (exit code, report)."""
    from companion.cli.report import summary_lines
    from companion.mavlink_io.tlog import TlogWriter
    from companion.mission import Mission, VehicleNotOurs
    from companion.evaluation.report import verdict, write_report
    from companion.logs.mcap import McapLog
    from companion.logs.sinks import LogSinks

    if say is None:
        say = (lambda _msg: None) if prep.quiet else (lambda msg: print(msg, flush=True))
    log = FlightLog(prep.log_dir)
    if prep.mcap:
        log = LogSinks(log, McapLog(prep.log_dir))
    tlog = TlogWriter(prep.log_dir / "flight.tlog")
    wall0 = time.monotonic()
    vehicle = await _open_vehicle(prep, tlog.observe)
    mission = None
    loop = asyncio.get_running_loop()
    # Ctrl-C / SIGTERM land the vehicle; the handlers stay until the report is written, so
    # a second Ctrl-C after touchdown cannot skip it.
    stop = lambda: mission.request_stop("interrupted") if mission else None  # noqa: E731
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            loop.add_signal_handler(sig, stop)
        except (NotImplementedError, RuntimeError):  # not the main thread / not Unix
            pass
    try:
        try:
            say(f"companion: {prep.name} via {prep.url} ({prep.config.link.backend}), log in {prep.log_dir}")
            mission = Mission(vehicle, prep.config, _survey(prep, log), log, say=say,
                              take_over=prep.take_over)
            outcome = await mission.run()
        except VehicleNotOurs as exc:
            raise InputError(str(exc)) from None
        finally:
            stats = vehicle.stats()
            await vehicle.close()
            tlog.close()
        if vehicle.autopilot is None:  # nothing flew: no report to compute, exit at once
            log.save({"scenario": prep.name, "url": prep.url, "outcome": dataclasses.asdict(outcome)})
            print(f"companion: no autopilot found ({outcome.reason if outcome.reason != 'not started' else outcome.error})",
                  flush=True)
            return 1, {}
        meta = {
            "scenario": prep.name,
            "url": prep.url,
            "config": prep.config,
            "outcome": dataclasses.asdict(outcome),
            "hover_source": outcome.hover_source,
            "hover_thrust_initial": outcome.hover_thrust,
            "link_stats": stats,
            "wall_time_s": time.monotonic() - wall0,
        }
        log.save(meta)
        report = write_report(prep.log_dir)
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                loop.remove_signal_handler(sig)
            except (NotImplementedError, RuntimeError):
                pass
    for line in summary_lines(report):
        print(line, flush=True)
    print(f"log and report in {prep.log_dir}", flush=True)
    # The exit status follows the report's verdict: landed, disarmed, no failsafe, no error.
    return (0 if outcome.ok and verdict(report) == "pass" else 1), report


def main(args: argparse.Namespace) -> int:
    prep = prepare(args)
    try:
        code, _ = asyncio.run(fly(prep))
    except OSError as exc:  # e.g. the port is taken
        print(f"companion: error: cannot open {prep.url}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    return code
