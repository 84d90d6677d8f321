"""SITL stub benchmark: prints the issue-5 figures (same as ``sitl-stub --bench``).

    /work/venv/bin/python benchmarks/sitl.py [--quick]

Real-time factor with no client (telemetry 50 Hz), in lockstep with a client process answering
every pose, telemetry rate errors, hover hold, 10 degree roll step, raw mj_step rate.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sitl_stub.bench import run_all  # noqa: E402


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="shorter runs")
    p.add_argument("--json", help="also write the figures to this JSON file")
    args = p.parse_args()
    res = run_all(quick=args.quick)
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
