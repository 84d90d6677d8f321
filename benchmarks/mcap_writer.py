"""The MCAP log writer's CPU per tick, per channel, over the rows of a real flight (issue 13).

    python benchmarks/mcap_writer.py FLIGHT_DIR_OR_TICKS_NPZ [--repeat 3]

Feeds the flight's rows to ``McapLog``'s consumer (in this thread, chunk by chunk as in flight)
and prints the process CPU (compression threads included) per tick: the whole writer, then with each channel muted (its cost is
the difference), then the chunk compression (zstd, lz4, none: CPU and file size).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from companion.logs.columns import TICK_COLUMNS
from companion.logs.mcap import McapLog


class _Mute:
    live_channel = None

    def log(self, msg, log_time: int) -> None:
        pass


def load_rows(path: Path) -> np.ndarray:
    z = np.load(path / "ticks.npz" if path.is_dir() else path)
    n = len(z["t"])
    return np.hstack([np.asarray(z[k], dtype=np.float64).reshape(n, w) for k, w in TICK_COLUMNS.items()])


def writer_cpu(rows: np.ndarray, mute: tuple = (), compression: str = "default", chunk: int = 64) -> tuple[float, int]:
    """Process CPU (us; the compressor's threads included) per row of the consumer writing ``rows``, and the file's size."""
    with tempfile.TemporaryDirectory() as d:
        log = McapLog(d, chunk_ticks=chunk, compression=compression)
        for name in mute:
            setattr(log.ch, name, _Mute())
        t0 = time.process_time()
        for a in range(0, len(rows), chunk):
            log._emit_rows(rows[a : a + chunk])
        cpu = time.process_time() - t0
        log.close()
        return cpu / len(rows) * 1e6, os.path.getsize(log.path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("ticks", type=Path)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    rows = load_rows(args.ticks)
    print(f"{len(rows)} rows of {args.ticks}")

    def best(**kw):
        return min((writer_cpu(rows, **kw) for _ in range(args.repeat)), key=lambda r: r[0])

    total, size = best()
    print(f"writer, all channels: {total:6.1f} us/tick  ({size / 1024:.0f} KiB, default compression)")
    for name in ("pose", "attitude", "setpoint", "error", "tick", "tf", "footprint", "path", "phase"):
        cpu, _ = best(mute=(name,))
        print(f"  {name:10s} {total - cpu:6.1f} us/tick")
    every = ("pose", "attitude", "setpoint", "error", "tick", "tf", "footprint", "path", "phase")
    cpu, _ = best(mute=every)
    print(f"  rest (row loop, tracker) {cpu:6.1f} us/tick")
    for comp in ("zstd", "lz4", "none"):
        cpu, size = best(compression=comp)
        print(f"compression {comp:5s}: {cpu:6.1f} us/tick, {size / 1024:.0f} KiB ({size / len(rows):.0f} B/tick)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
