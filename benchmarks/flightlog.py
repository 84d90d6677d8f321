"""Flight log memory and cost: `python benchmarks/flightlog.py [--ticks N] [--chunk N] [--mcap] [--period-us P]`.

Logs N ticks (default 90,000: 30 minutes at 50 Hz) of survey-like fields into a FlightLog in a
temporary folder (and, with ``--mcap``, into an McapLog beside it, as the mission would), and
prints the process RSS at 10 % and 90 % of the flight, the microseconds per ``tick()`` call of
each log (mean, p50, p99, p99.9, max), and the time ``save()`` takes. ``--period-us`` sleeps
between ticks as a control loop waits for the next pose (0: back to back). Issue 13's goal:
RSS flat within 10 % from 10 % to 90 %.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import numpy as np

from companion.logs.flightlog import FlightLog


def rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def log_flight(directory: str, n_ticks: int, chunk_ticks: int, mcap: bool = False, period_us: float = 0.0) -> dict:
    """Log ``n_ticks`` streaming ticks; returns RSS at 10/90 % and per-call times (ns) per log."""
    logs = {"FlightLog": FlightLog(directory, chunk_ticks=chunk_ticks)}
    if mcap:
        from companion.logs.mcap import McapLog

        logs["McapLog"] = McapLog(directory)
    rng = np.random.default_rng(0)
    p = rng.normal(size=3)
    v = rng.normal(size=3)
    q = (1.0, 0.0, 0.0, 0.0)
    times = {name: np.full(n_ticks, 0, dtype=np.int64) for name in logs}  # touched before the 10 % mark
    rss = {}
    marks = {n_ticks // 10: 10, (9 * n_ticks) // 10: 90}
    clock = time.perf_counter_ns
    pause = period_us * 1e-6
    for k in range(n_ticks):
        t = k * 0.02
        fields = dict(
            t=t, position=p, velocity=v, q=q, target_position=p, target_velocity=v, position_error=0.01,
            gamma=t, gamma_max=t + 1.0, planner_state=1, u_des=v, rpy=(0.0, 0.01, 0.2), thrust=0.5,
            hover_thrust=0.49, tick_us=80.0, latency_us=150.0, surveying=1.0, streaming=1.0, airborne=1.0,
            sent_wall_s=1.7e9 + t,
        )
        for name, log in logs.items():
            t0 = clock()
            log.tick(**fields)
            times[name][k] = clock() - t0
        if k in marks:
            rss[marks[k]] = rss_bytes()
        if pause:
            time.sleep(pause)
    t0 = time.perf_counter()
    errors = [e for log in logs.values() for e in log.save({"bench": True})]
    save_s = time.perf_counter() - t0
    return {"rss": rss, "tick_ns": times, "save_s": save_s, "errors": errors, "ticks": len(logs["FlightLog"])}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=90_000)
    ap.add_argument("--chunk", type=int, default=4096)
    ap.add_argument("--mcap", action="store_true", help="log into an McapLog too")
    ap.add_argument("--period-us", type=float, default=0.0, help="sleep between ticks (us)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        r = log_flight(d, args.ticks, args.chunk, args.mcap, args.period_us)
        sizes = {n: os.path.getsize(os.path.join(d, n)) for n in ("ticks.npz", "flight.mcap") if os.path.exists(os.path.join(d, n))}
    r10, r90 = r["rss"][10], r["rss"][90]
    print(f"ticks {r['ticks']}  chunk {args.chunk}  period {args.period_us:.0f} us  log errors {len(r['errors'])}")
    print(f"RSS at 10 %: {r10 / 1e6:.1f} MB, at 90 %: {r90 / 1e6:.1f} MB, ratio {r90 / r10:.3f} "
          f"({(r90 - r10) / (0.8 * args.ticks):.1f} B per tick)")
    for name, ns in r["tick_ns"].items():
        us = ns / 1000.0
        print(f"{name}.tick() us: mean {us.mean():.2f}  p50 {np.percentile(us, 50):.2f}  p99 {np.percentile(us, 99):.2f}  "
              f"p99.9 {np.percentile(us, 99.9):.1f}  max {us.max():.0f}")
    print(f"save() {r['save_s']:.2f} s, " + ", ".join(f"{n} {s / 1e6:.1f} MB" for n, s in sizes.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
