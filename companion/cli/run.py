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
from companion.cli.maparg import add_home_argument, is_georeferenced, pending_map, read_map
from companion.scenario import builtin_path, load_scenario

MAX_DURATION_S = 86_400.0  # the range of mission.duration_s
LIVE_FLUSH_S = 0.1  # with --live, ticks reach the viewer at most this much wall time late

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
    parser.add_argument("--fleet", metavar="FILE", help="fly as a member of a fleet: YAML with the fleet keys (vehicle_id, Zenoh listen/connect endpoints, ...)")
    add_live_arguments(parser)


def add_live_arguments(parser: argparse.ArgumentParser) -> None:
    from companion.live.server import DEFAULT_HOST, DEFAULT_PORT

    parser.add_argument("--live", action="store_true", help="serve the flight to Foxglove (WebSocket, the flight.mcap channels) while it flies")
    parser.add_argument("--live-host", default=DEFAULT_HOST, metavar="IP", help=f"address the live server binds (default {DEFAULT_HOST})")
    parser.add_argument("--live-port", type=int, default=DEFAULT_PORT, metavar="PORT", help=f"live server port (default {DEFAULT_PORT}, Foxglove's)")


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
    pending_map: Any = None  # a georeferenced --map without --home: placed from the vehicle's home
    live: tuple[str, int] | None = None  # (host, port) of the live Foxglove server
    fleet: Any | None = None  # FleetConfig of a fleet member (issue 18), else None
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
    map_path = pending = None
    try:
        if args.scenario:
            sc = load_scenario(args.scenario, base)
            config, umap, waypoints, start, name = sc.config, sc.umap, sc.waypoints, sc.start, sc.name
            pending = sc.pending_map
        else:
            config = from_dict(CompanionConfig, base)
            map_path = Path(args.map) if args.map else builtin_path("maps", "default.yaml")
            name = map_path.stem
            if is_georeferenced(map_path) and args.home is None:
                pending = pending_map(map_path)  # read and checked now, placed at connect
            else:
                umap = read_map(map_path, config.maps, args.home, say=None if args.quiet else print)
            if is_georeferenced(map_path):
                map_path = None  # placed once from --home; not watched for updates
    except MemoryError:  # e.g. a .npy header claiming a huge array: refuse, never a traceback
        raise InputError(f"{args.scenario or args.map}: map too large to load into memory") from None
    if args.start is not None:
        start = _parse_start(args.start)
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
    if pending is not None and config.link.backend != "pymavlink":
        raise InputError("--map: placing a georeferenced map from the vehicle's home needs --backend pymavlink;"
                         " give --home LAT,LON[,ALT] with mavsdk")
    from companion.sensor.build import flight_config

    try:
        config, sensor, notes = flight_config(config)
    except ValueError as exc:
        raise InputError(f"{args.config or 'config'}: {exc}") from None
    for note in notes if not args.quiet else ():
        print(f"sensor: {note}")
    if args.estimator and umap is None:
        raise InputError("--estimator needs a map (a scenario with fixed waypoints has none)")
    fleet = _fleet(args, config, umap)
    if fleet is not None:
        from companion.fleet.separation import altitude_for

        alt = altitude_for(fleet.vehicle_id, config.mission.altitude_m, fleet.altitude_layer_m)
        config = dataclasses.replace(config, fleet=fleet, mission=dataclasses.replace(config.mission, altitude_m=alt))
        if any(fleet.home_ned[:2]) and umap is not None:  # a NED map in the fleet's frame: into this member's
            from companion.fleet.frames import to_member_frame

            try:
                umap = to_member_frame(umap, fleet.home_ned)
            except ValueError as exc:
                raise InputError(str(exc)) from None
    if umap is not None and start is not None:  # the start is in the vehicle's frame (a member's own)
        b = umap.bounds
        if not (b[0] <= start[0] <= b[1] and b[2] <= start[1] <= b[3]):
            raise InputError(f"--start ({start[0]:g}, {start[1]:g}) is outside the map bounds "
                             f"[{', '.join(format(float(v), 'g') for v in b)}] (north_min, north_max, east_min, east_max)"
                             f"{' (in the frame of this member)' if fleet is not None and any(fleet.home_ned[:2]) else ''}")
    stamp = datetime.now(timezone.utc).strftime("%Y%m%d-%H%M%S")
    log_dir = Path(args.log_dir) if args.log_dir else Path("runs") / f"{name}-{stamp}"
    check_log_dir(log_dir)  # under a file, a link loop, unwritable, no room: one line, exit 2
    live = None
    if args.live:
        from companion.live.server import check_bind

        live = check_bind(args.live_host, args.live_port)
    return Prepared(args.url, config, umap, map_path, waypoints, start, log_dir, name, args.estimator, args.quiet,
                    args.take_over, not args.no_mcap, pending, live, fleet, sensor)


def _fleet(args: argparse.Namespace, config: CompanionConfig, umap):
    """Issue 18: the fleet member's config (``--fleet FILE`` over the config's ``fleet``
    section), or None for a single vehicle."""
    cfg = config.fleet
    if args.fleet:
        from companion.fleet.member import load_fleet_file

        cfg = load_fleet_file(args.fleet, cfg)
    if cfg.vehicle_id < 1:
        return None
    if umap is None:
        raise InputError("--fleet: a fleet surveys a map (a scenario with fixed waypoints has none)")
    if args.estimator:
        raise InputError("--fleet: --estimator runs once for the whole fleet, not in each member: run `companion "
                         "map-publish --estimator --from MAP --to FLEET.npz --flight-log DIR1 --flight-log DIR2@N,E ...` "
                         "(one estimator, every member's log) and fly each member with --map FLEET.npz "
                         "(or: companion demo --vehicles N --estimator)")
    if config.sensor.altitude_per_peak:
        raise InputError("--fleet: sensor.altitude_per_peak is not supported in a fleet (each member keeps its "
                         "altitude layer, the second barrier of the separation): set it false")
    return cfg


def map_sources(prep: Prepared):
    """``(map_source, estimator)`` of a flight: the simulated estimator (``--estimator``), a
    watched map file (moved into a fleet member's frame at each reload when it has a
    ``home_ned``), or neither."""
    map_source = estimator = None
    if prep.umap is not None and prep.estimator:
        from companion.maps.sources import EstimatorConfig, SimulatedEstimator

        map_source = estimator = SimulatedEstimator(
            prep.umap, EstimatorConfig(sensor_radius_m=prep.config.planner.sensor_radius_m,
                                       period_s=prep.config.mission.estimator_period_s),
            sensor=None if prep.config.sensor.model == "disc" else prep.sensor)
    elif prep.umap is not None and prep.map_path is not None:
        from companion.maps.sources import FileMapSource

        home = prep.config.fleet.home_ned
        loader = None
        if any(home[:2]):  # the file is in the fleet's frame: each reload is moved into this member's
            from companion.fleet.frames import to_member_frame
            from companion.maps.io import parse_map

            def loader(data, path, limits):
                return to_member_frame(parse_map(data, path, limits), home)

        map_source = FileMapSource(prep.map_path, loader=loader, initial=prep.umap, limits=prep.config.maps)
    return map_source, estimator


def _survey(prep: Prepared, log: FlightLog, member=None):
    """The one owner of the map, the planner and the coverage (map sources built here);
    ``member``: a ``companion.fleet.member.FleetMember`` (issue 18) or None."""
    from companion.mission import Survey
    from companion.planner.altitude_plan import altitude_plan_for

    map_source, estimator = map_sources(prep)
    m = prep.config.mission
    return Survey(log, prep.config.planner, umap=prep.umap, waypoints=prep.waypoints,
                  start_xy=prep.start, map_source=map_source, estimator=estimator,
                  target_score=m.target_score, buffer=m.planner_buffer,
                  poll_period_s=m.map_poll_period_s, pending_map=prep.pending_map,
                  make_source=None if member is None else member.make_source,
                  separation=None if member is None else member.node, sensor=prep.sensor,
                  airspace=None if member is None else member.airspace,
                  altitude_plan=altitude_plan_for(prep.config.sensor, prep.sensor, prep.config.follower.v_des))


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
    view = server = status = None
    if prep.mcap or prep.live or not prep.quiet:  # the file, the live view, the status line
        view = McapLog(prep.log_dir, write_file=prep.mcap, sensor_radius_m=prep.config.planner.sensor_radius_m,
                       duration_s=prep.config.mission.duration_s, flush_period_s=LIVE_FLUSH_S if prep.live else None,
                       live=prep.live is not None)
        log = LogSinks(log, view)
    if prep.live:
        from companion.live.server import LiveServer

        server = LiveServer(view.live_context, *prep.live, on_subscribe=view.repeat_latched)
        say(f"companion: live view on {server.url} (Foxglove: open connection, Foxglove WebSocket; layout: companion layout)")
    tlog = TlogWriter(prep.log_dir / "flight.tlog")
    wall0 = time.monotonic()
    member = None
    try:
        if prep.fleet is not None:  # before the vehicle: a session that cannot open sends nothing
            from companion.fleet.member import FleetMember

            member = FleetMember(prep.fleet, prep.umap, prep.config.planner, altitude_m=prep.config.mission.altitude_m)
            say(f"companion: fleet member {prep.fleet.vehicle_id} (layer {prep.config.mission.altitude_m:g} m)")
        vehicle = await _open_vehicle(prep, tlog.observe)
    except BaseException:
        if server is not None:
            server.stop()
        if member is not None:
            member.close()
        raise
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
            mission = Mission(vehicle, prep.config, _survey(prep, log, member), log, say=say,
                              take_over=prep.take_over)
            if view is not None and not prep.quiet:
                status = _status_line(view, mission, vehicle).start()
            outcome = await mission.run()
        except VehicleNotOurs as exc:
            raise InputError(str(exc)) from None
        finally:
            if status is not None:
                status.stop()
            stats = vehicle.stats()
            await vehicle.close()
            tlog.close()
            if member is not None:
                member.close(prep.log_dir)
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
        if server is not None:  # after the log is finished: a viewer sees the flight's last score
            server.stop()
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


def _status_line(view, mission, vehicle):
    """The status line: reads the log's flight-so-far, the mission's state and the link ages."""
    from companion.live.status import LinkHealth, StatusLine, status_text

    def read() -> str:
        return status_text(view.state(), mission.state.value,
                           LinkHealth(vehicle.pose_age(), vehicle.heartbeat_age()))

    return StatusLine(read)


def main(args: argparse.Namespace) -> int:
    prep = prepare(args)
    try:
        code, _ = asyncio.run(fly(prep))
    except OSError as exc:  # e.g. the port is taken
        print(f"companion: error: cannot open {prep.url}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    return code
