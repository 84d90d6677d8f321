"""`companion map-publish`: publish maps where `companion run --map PATH` watches them.

Two forms:

* ``companion map-publish MAP --to PATH``: validate ``MAP`` (every check of ``load_map``) and
  write it atomically at ``PATH`` (a temporary file in the same folder, fsync, ``os.replace``),
  so the running companion sees exactly one new map. ``PATH`` must hold its bounds: ``.yaml``,
  ``.npz`` or ``.csv`` (any map can be published as ``.npz``, a mixture sampled at
  ``--resolution``). A bad ``MAP`` is refused (exit 2) and ``PATH`` is left as it was.
* ``companion map-publish --estimator --from MAP --to PATH.npz --flight-log DIR``: the simulated
  estimator as a separate process (the shape a real estimation filter takes). It learns what
  was flown by reading, read-only, the raw MAVLink log that ``companion run`` writes live in
  its log folder (``DIR/flight.tlog``): every ``LOCAL_POSITION_NED`` the vehicle sent, at the
  vehicle's time (``time_boot_ms``). Every ``--period`` seconds of vehicle time it publishes
  the estimated ``.npz`` map at ``PATH`` (only when it changed); if ``PATH`` does not exist
  it first publishes the prior ``MAP``, so ``companion run --map PATH`` can start from it. It
  keeps only the current map in memory. It stops after ``--idle-exit`` seconds without new
  log data (once data came), after ``--max-maps`` publications, or on Ctrl-C.
  The companion buffers its ``flight.tlog`` (64 KiB), so positions reach the estimator a few
  seconds late; the maps are still stamped with the vehicle time they describe.
* A fleet (issue 18): ``--flight-log DIR`` once per member, ``DIR@N,E`` placing that member's
  home in the fleet's shared frame (else the ``home_ned`` of ``DIR/fleet.yaml`` when there is
  one, else 0,0): one estimator observes every member's positions (moved into the shared
  frame, each member's track swept on its own) and publishes one map in the shared frame
  (``--from`` is in it) that every member watches (``companion run --fleet F --map PATH``
  moves each version into its own frame). Its clock is the slowest live member's vehicle time
  (``companion.fleet.estimator_clock``): a member's observations are applied in time order
  once every member still sending has reached their time; a member silent for ``--idle-exit``
  seconds no longer holds the clock; the estimator stops when all are.

Exit status: 0 on success, 2 on bad input (one line on stderr naming the file).
"""

from __future__ import annotations

import argparse
import os
import struct
import sys
import time
from pathlib import Path

from companion.cli.maparg import is_georeferenced, parse_home, read_map
from companion.errors import InputError

__all__ = ["add_arguments", "main", "TlogPositions"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.description = __doc__
    parser.add_argument("map", nargs="?", metavar="MAP", help="the map to publish (YAML mixture or grid, .npz, .csv)")
    parser.add_argument("--to", metavar="PATH", required=True, help="where `companion run --map PATH` watches")
    parser.add_argument("--resolution", type=float, default=0.2, help="cell (m) when a mixture is published as .npz (default 0.2)")
    est = parser.add_argument_group("simulated estimator")
    est.add_argument("--estimator", action="store_true", help="run the simulated estimator, publishing every period")
    est.add_argument("--from", dest="prior", metavar="MAP", help="the prior map of the estimator")
    est.add_argument("--flight-log", metavar="DIR[@N,E]", action="append",
                     help="the flight log folder of `companion run` (its flight.tlog is read); once per fleet member, "
                          "@N,E: that member's home in the fleet's frame (default: DIR/fleet.yaml's home_ned, or 0,0)")
    est.add_argument("--period", type=float, default=5.0, help="vehicle seconds between publications (default 5)")
    est.add_argument("--p-detect", type=float, default=0.8, help="detection probability under the footprint (default 0.8)")
    est.add_argument("--regrow", type=float, default=60.0, help="time constant (s) of the regrowth toward the prior (default 60)")
    est.add_argument("--radius", type=float, default=1.0, help="sensor footprint radius in metres (default 1)")
    est.add_argument("--idle-exit", type=float, default=10.0, help="stop after this many wall seconds without new log data (default 10)")
    est.add_argument("--max-maps", type=int, default=0, help="stop after this many publications (default 0: no limit)")
    est.add_argument("--quiet", action="store_true", help="print nothing but errors")
    est.add_argument("--home", metavar="LAT,LON[,ALT]",
                     help="the vehicle's home: places a GeoTIFF/GeoJSON --from map, and writes each published map "
                          "also as a georeferenced GeoTIFF beside --to (same name, .tif)")


class TlogPositions:
    """Follow a growing ``.tlog`` read-only: the vehicle's ``LOCAL_POSITION_NED`` as
    ``(t_s, north_m, east_m)`` (``t_s`` from ``time_boot_ms``). Partial records are kept for
    the next read; frames that do not decode (or fail their CRC) are skipped."""

    _STAMP = struct.Struct(">Q")

    def __init__(self, path):
        from pymavlink.dialects.v20 import common

        self.path = Path(path)
        self._offset = 0
        self._pending = b""
        self._mav = common.MAVLink(None)
        self._mav.robust_parsing = True
        self.frames = 0

    @staticmethod
    def _frame_length(buf: bytes, i: int) -> int | None:
        if i >= len(buf):
            return None
        magic = buf[i]
        if magic == 0xFE and i + 2 <= len(buf):
            return 8 + buf[i + 1]
        if magic == 0xFD and i + 3 <= len(buf):
            return 12 + buf[i + 1] + (13 if buf[i + 2] & 1 else 0)
        return None if i + 3 > len(buf) else -1

    def read(self) -> list[tuple[float, float, float]]:
        """Positions appended since the last call (empty if none, or no file yet)."""
        try:
            with open(self.path, "rb") as f:
                f.seek(self._offset)
                chunk = f.read(1 << 22)
        except OSError:
            return []
        self._offset += len(chunk)
        buf = self._pending + chunk
        out, i = [], 0
        while i + 8 < len(buf):
            n = self._frame_length(buf, i + 8)
            if n is None or i + 8 + n > len(buf):
                break
            if n < 0:  # not a frame start: resynchronise on the next byte
                i += 1
                continue
            frame = buf[i + 8 : i + 8 + n]
            i += 8 + n
            self.frames += 1
            try:
                msgs = self._mav.parse_buffer(frame) or []
            except Exception:  # noqa: BLE001 - a damaged frame in someone else's log is skipped
                continue
            for m in msgs:
                if m.get_type() == "LOCAL_POSITION_NED":
                    out.append((m.time_boot_ms / 1000.0, float(m.x), float(m.y)))
        self._pending = buf[i:]
        return out


def _publish_once(args) -> int:
    from companion.maps.publish import publish_map_file

    if args.map is None:
        raise InputError("map-publish: give MAP (or --estimator --from MAP)")
    if not (args.resolution > 0 and args.resolution < 1e3):
        raise InputError(f"--resolution: expected a positive cell size in metres, got {args.resolution:g}")
    umap = publish_map_file(args.map, args.to, resolution=args.resolution)
    print(f"map-publish: {args.map} ({umap!r}) -> {args.to}")
    return 0


def _estimator_config(args):
    from companion.maps.sources import EstimatorConfig

    for name, value, ok in (("--period", args.period, 0 < args.period <= 3600), ("--idle-exit", args.idle_exit, args.idle_exit >= 0),
                            ("--max-maps", args.max_maps, args.max_maps >= 0)):
        if not ok:
            raise InputError(f"{name}: out of range ({value!r})")
    try:
        return EstimatorConfig(period_s=args.period, p_detect=args.p_detect, regrow_time_s=args.regrow,
                               sensor_radius_m=args.radius, resolution_m=args.resolution,
                               edge_m=min(0.4, args.radius))
    except InputError as exc:
        raise InputError(f"map-publish --estimator: {exc}") from None


def _write_geotiff_atomically(path: Path, grid, home) -> None:
    """``grid`` (local NED of ``home``) as a WGS84 GeoTIFF at ``path``, replaced in one rename."""
    from companion.geo import write_geotiff

    tmp = path.with_name(f".{path.name}.tmp")
    write_geotiff(tmp, grid, home, "EPSG:4326", earth="px4_sphere")
    os.replace(tmp, path)


def _member_log(text: str) -> tuple[Path, tuple[float, float]]:
    """``DIR`` or ``DIR@N,E`` of ``--flight-log``: the folder and the member's home (shared frame)."""
    folder, sep, tail = text.rpartition("@")
    if sep:
        try:
            home = tuple(float(v) for v in tail.split(","))
        except ValueError:
            home = ()
        if len(home) != 2 or not all(abs(v) <= 1e5 for v in home):  # also refuses NaN
            raise InputError(f"--flight-log {text}: expected DIR@N,E with the home's north, east in metres")
        log_dir = Path(folder)
    else:
        log_dir, home = Path(text), (0.0, 0.0)
        if (log_dir / "fleet.yaml").is_file():
            from companion.fleet.member import load_fleet_file

            home = tuple(load_fleet_file(log_dir / "fleet.yaml").home_ned[:2])
    if log_dir.exists() and not log_dir.is_dir():
        raise InputError(f"--flight-log {log_dir}: not a folder")
    return log_dir, (float(home[0]), float(home[1]))


def _run_estimator(args) -> int:
    from companion.maps import load_map
    from companion.maps.publish import grid_npz_bytes, write_atomically
    from companion.maps.sources import SimulatedEstimator

    if args.map is not None or args.prior is None or not args.flight_log:
        raise InputError("map-publish --estimator: give --from MAP and --flight-log DIR (and no positional MAP)")
    if Path(args.to).suffix.lower() != ".npz":
        raise InputError(f"--to {args.to}: the estimator publishes .npz grids (name the file *.npz)")
    members = [_member_log(text) for text in args.flight_log]
    cfg = _estimator_config(args)
    say = (lambda _m: None) if args.quiet else (lambda m: print(m, flush=True))
    home = None if args.home is None else parse_home(args.home)
    # a georeferenced prior is placed at --home; a local one is taken as in that home's frame already
    prior = read_map(args.prior, None, args.home, say=say) if is_georeferenced(args.prior) else load_map(args.prior)
    est = SimulatedEstimator(prior, cfg)

    def publish(grid) -> None:
        write_atomically(args.to, grid_npz_bytes(grid, version=est.published))  # 0: the prior
        if home is not None:  # the same map, georeferenced, for a GIS or a ground station
            _write_geotiff_atomically(Path(args.to).with_suffix(".tif"), grid, home)

    if not Path(args.to).exists():
        publish(est.current)
        say(f"map-publish: prior {args.prior} -> {args.to}")
    return _follow(args, est, members, publish, say)


def _follow(args, est, members, publish, say) -> int:
    """Feed ``est`` from the members' logs on the fleet clock until they all stop."""
    from companion.fleet.estimator_clock import FleetClock

    tlogs = [TlogPositions(d / "flight.tlog") for d, _ in members]
    fleet = " (fleet clock: the slowest member's time)" if len(members) > 1 else ""
    clock = FleetClock(range(len(members)), args.idle_exit, time.monotonic())
    last_data, started, t_fed = time.monotonic(), False, [None] * len(members)

    def feed(observations) -> bool:  # True when --max-maps is reached
        for t, k, north, east in observations:
            new = est.observe((north, east), t, track=k)
            if new is not None:
                publish(new)
                say(f"map-publish: estimated map {est.published} at t={t:.1f} s (vehicle){fleet} -> {args.to}")
                if args.max_maps and est.published >= args.max_maps:
                    return True
        return False

    try:
        while True:
            now = time.monotonic()
            for k, (tlog, (_, home)) in enumerate(zip(tlogs, members)):
                kept = []
                for t, north, east in tlog.read():
                    if t_fed[k] is not None and t < t_fed[k] + 0.05:
                        continue  # ~20 Hz is plenty for the footprint
                    t_fed[k] = t
                    kept.append((t, north + home[0], east + home[1]))  # into the fleet's shared frame
                if kept:
                    last_data, started = now, True
                clock.add(k, kept, now)
            if feed(clock.release(now)):
                return 0
            if started and now - last_data > args.idle_exit:
                feed(clock.flush())
                say(f"map-publish: no new flight log data for {args.idle_exit:g} s; {est.published} maps published")
                return 0
            time.sleep(0.1)
    except KeyboardInterrupt:
        print(f"map-publish: interrupted; {est.published} maps published", file=sys.stderr)
        return 0


def main(args: argparse.Namespace) -> int:
    return _run_estimator(args) if args.estimator else _publish_once(args)
