"""`companion bench hostile`: the hostile-input corpus, a table by class (issue 14).

Runs every case of ``testkit.hostile_cases`` (hand-written files, CLI arguments, and seeded
generated YAML trees, mutated maps and mutated ``.npy`` files) through ``companion plan`` or
``companion run --url udp://127.0.0.1:<closed port>`` in-process, and prints per class: cases
tried, refused cleanly (exit 2, one line on stderr naming the file and the key, no traceback,
nothing on stdout, no flight log), accepted (generated input that is a valid map: ``plan``
exits 0), failed, and the worst and median time to refuse. Failed cases are listed after the
table. Goal: every case refused cleanly (or, if generated and valid, planned), each within 2 s.
Exit status 1 if any case failed.
"""

from __future__ import annotations

import argparse
import socket
import statistics
import tempfile
from pathlib import Path

from testkit.hostile_cases import corpus, judge, run_case
from testkit.hostile_generated import generated_cases
from companion.live.progress import track

__all__ = ["add_arguments", "main", "run_corpus", "closed_udp_url"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--generated", type=int, default=40, help="generated cases per kind (default 40; 3 kinds)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the generated cases (default 0)")
    parser.add_argument("--only", metavar="TEXT", help="run only the cases whose class or name contains TEXT")


def closed_udp_url() -> str:
    """A loopback UDP URL on a port that was free a moment ago (nothing answers there)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    return f"udp://127.0.0.1:{port}"


def run_corpus(cases, folder: Path, url: str):
    """[(case, outcome, verdict)]: verdict None when the case was handled cleanly."""
    rows = []
    for i, case in track(list(enumerate(cases)), "hostile cases"):
        where = folder / f"case{i:04d}"
        outcome = run_case(case, where, url)
        rows.append((case, outcome, judge(case, outcome, where)))
    return rows


def _table(rows) -> list[str]:
    classes: dict[str, list] = {}
    for row in rows:
        classes.setdefault(row[0].cls, []).append(row)
    head = f"{'class':<16} {'tried':>6} {'refused':>8} {'accepted':>9} {'failed':>7} {'worst s':>8} {'median s':>9}  worst case"
    lines = [head, "-" * len(head)]
    for cls, group in list(classes.items()) + [("all", rows)]:
        refused = [(o.seconds, c.name) for c, o, v in group if v is None and o.code == 2]
        accepted = sum(1 for c, o, v in group if v is None and o.code == 0)
        failed = sum(1 for _, _, v in group if v is not None)
        worst = max(refused) if refused else (float("nan"), "")
        median = statistics.median(t for t, _ in refused) if refused else float("nan")
        lines.append(f"{cls:<16} {len(group):>6} {len(refused):>8} {accepted:>9} {failed:>7} "
                     f"{worst[0]:>8.3f} {median:>9.3f}  {worst[1]}")
    return lines


def main(args: argparse.Namespace) -> int:
    cases = corpus() + generated_cases(args.generated, args.seed)
    if args.only:
        cases = [c for c in cases if args.only in c.cls or args.only in c.name]
    url = closed_udp_url()
    with tempfile.TemporaryDirectory(prefix="bench-hostile-") as tmp:
        rows = run_corpus(cases, Path(tmp), url)
    print(f"companion bench hostile: {len(rows)} cases via `companion plan` and `companion run --url {url}`")
    for line in _table(rows):
        print(line)
    failed = [(c, o, v) for c, o, v in rows if v is not None]
    for c, o, v in failed:
        print(f"FAILED {c.cls} / {c.name}: {v}")
    slow = sum(1 for c, o, v in rows if v is None and o.code == 2 and o.seconds > 2.0)
    print(f"refused within 2 s: {sum(1 for c, o, v in rows if v is None and o.code == 2) - slow} of "
          f"{sum(1 for c, o, v in rows if v is None and o.code == 2)} refusals; failed: {len(failed)}")
    return 1 if failed else 0
