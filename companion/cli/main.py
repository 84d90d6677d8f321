"""`companion` command line: run | plan | demo | report | map-publish | layout | bench.

Each sub-command lives in its own module of this package exposing
``add_arguments(parser)`` and ``main(args) -> int``; benchmarks live in the shipped test kit,
``testkit.bench``, with the same two functions. Exit status: 0 on success, 2 on bad input
with one clear line on stderr, 1 when a run itself fails.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys
from typing import Sequence

from companion.errors import InputError

# (name, module, one-line help); a command is offered only once its module exists.
COMMANDS = (
    ("run", "companion.cli.run", "fly a surveillance mission through a MAVLink autopilot"),
    ("plan", "companion.cli.plan", "plan waypoints over a map without a vehicle"),
    ("demo", "companion.cli.demo", "start the SITL stub and fly the default scenario"),
    ("report", "companion.cli.report", "write report.json and figures from a flight log"),
    ("map-publish", "companion.cli.map_publish", "publish a map atomically where `companion run --map` watches it"),
    ("layout", "companion.cli.layout", "print the Foxglove layout for live flights and flight.mcap (> survey.json)"),
)
BENCHMARKS = (
    ("planner", "testkit.bench.planner", "Chapter 2 protocol: iterations, convergence, cost"),
    ("follower", "testkit.bench.follower", "tracking RMSE, speed and tick time of the follower"),
    ("coverage", "testkit.bench.coverage", "surveillance score against baselines"),
    ("e2e", "testkit.bench.e2e", "the thesis's flight tests through the SITL stub"),
    ("faults", "testkit.bench.faults", "link faults, spoofing and failsafes"),
    ("hostile", "testkit.bench.hostile", "hostile-input corpus: tried, refused cleanly, worst time to refuse"),
    ("vehicles", "testkit.bench.vehicles", "every stub airframe x the thesis flights, default config"),
    ("updates", "testkit.bench.updates", "map updates in flight: once per change, tracking and scores through replans"),
    ("field", "testkit.bench.field", "field scale: 1 km2 georeferenced map, 8 m/s in wind, plan/report time, coverage"),
    ("latency", "testkit.bench.latency", "setpoint gaps, CPU per tick, real-time factor, RSS; slow maps, a slow CPU"),
    ("world", "testkit.bench.world", "seeded random flights (airframes, maps, sensors, updates, wind, load), the worst case"),
    ("fleet", "testkit.bench.fleet", "a fleet of 1, 2, 3, 5 members: time to the single vehicle's score, separation, a killed member, bytes/s"),
)


def _available(entries):
    for name, module, help_text in entries:
        if importlib.util.find_spec(module) is not None:
            yield name, module, help_text


class _Parser(argparse.ArgumentParser):
    """argparse that exits 2 with one line (not the whole usage) on bad arguments."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="companion", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name, module, help_text in _available(COMMANDS):
        p = sub.add_parser(name, help=help_text, description=help_text)
        mod = importlib.import_module(module)
        mod.add_arguments(p)
        p.set_defaults(_main=mod.main)
    bench = sub.add_parser("bench", help="benchmarks that print the issues' figures")
    bench_sub = bench.add_subparsers(dest="benchmark", required=True, parser_class=_Parser)
    for name, module, help_text in _available(BENCHMARKS):
        p = bench_sub.add_parser(name, help=help_text, description=help_text)
        mod = importlib.import_module(module)
        mod.add_arguments(p)
        p.set_defaults(_main=mod.main)
    return parser


# Options whose value is a coordinate pair that may start with a minus sign ("-9,9"), which
# argparse would otherwise take for an option.
_PAIR_OPTIONS = ("--start",)


def _join_negative_pairs(argv: Sequence[str]) -> list[str]:
    out: list[str] = []
    it = iter(argv)
    for arg in it:
        if arg in _PAIR_OPTIONS:
            value = next(it, None)
            if value is not None:
                out.append(f"{arg}={value}")
                continue
        out.append(arg)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(_join_negative_pairs(sys.argv[1:] if argv is None else argv))
    try:
        return int(args._main(args) or 0)
    except InputError as exc:
        print(f"companion: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("companion: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
