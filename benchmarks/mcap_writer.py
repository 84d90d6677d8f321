"""The MCAP log writer's CPU per tick, per message kind, over the rows of a real flight (issue 13).

    python benchmarks/mcap_writer.py FLIGHT_DIR_OR_TICKS_NPZ [--repeat 3] [--kinds]

Feeds the flight's rows to ``McapLog``'s consumer (in this thread, chunk by chunk as in flight)
and prints the process CPU per tick (the compressor's threads included): the whole writer,
then the chunk compression (zstd, lz4, none: CPU and file size). ``--kinds`` also times each
per-tick message kind alone, the way it is written now (numpy, a chunk at a time) against one
message at a time (Foxglove SDK objects, JSON text with ``%r`` or ``%.9g`` floats). Run it with
``PYTHONPATH`` at an older checkout to measure that one's writer (``--kinds`` needs this one).
"""

from __future__ import annotations

import argparse
import inspect
import os
import sys
import tempfile
import time
from pathlib import Path

import foxglove
import numpy as np

from companion.logs.columns import TICK_COLUMNS
from companion.logs.mcap import McapLog

CHUNK = 64


def load_rows(path: Path) -> np.ndarray:
    z = np.load(path / "ticks.npz" if path.is_dir() else path)
    n = len(z["t"])
    return np.hstack([np.asarray(z[k], dtype=np.float64).reshape(n, w) for k, w in TICK_COLUMNS.items()])


def load_maps(path: Path) -> list:
    """The flight's maps (time, map), when ``path`` is a flight folder with them."""
    if not (path.is_dir() and (path / "map.npz").exists()):
        return []
    from companion.logs.record import read_flight_log

    return [(t, umap) for t, umap, _means in read_flight_log(path).maps]


def writer_cpu(rows: np.ndarray, compression: str = "default", maps=()) -> tuple[float, int]:
    """Process CPU (us) per row of the consumer writing ``rows`` (``maps`` given at their
    times: the score and residual follow them), and the file's size."""
    with tempfile.TemporaryDirectory() as d:
        kw = {"compression": compression} if compression != "default" else {}
        log = McapLog(d, chunk_ticks=CHUNK, **kw)
        pending = sorted(maps, key=lambda m: m[0])
        t0 = time.process_time()
        for a in range(0, len(rows), CHUNK):
            while pending and pending[0][0] <= rows[min(a + CHUNK, len(rows)) - 1, 0]:
                log._emit_map(*pending.pop(0))
            log._emit_rows(rows[a : a + CHUNK])
        log.close()
        cpu = time.process_time() - t0
        return cpu / len(rows) * 1e6, os.path.getsize(log.path)


def _json_format(names, fmt: str):
    """JSON text of the columns ``names`` with one ``%`` format per message (floats as ``fmt``)."""
    parts, pick, a0 = [], [], {}
    a = 0
    for name, w in TICK_COLUMNS.items():
        a0[name] = (a, w)
        a += w
    for name in names:
        a, w = a0[name]
        parts.append(f'"{name}": ' + (fmt if w == 1 else "[" + ", ".join([fmt] * w) + "]"))
        pick.extend(range(a, a + w))
    text = "{" + ", ".join(parts) + "}"
    return lambda row: text % tuple([row[i] for i in pick])


def kinds(rows: np.ndarray, repeat: int) -> list[tuple[str, float]]:
    """(label, us per tick) of each way of writing each per-tick message kind."""
    from foxglove import messages as fm

    from companion.logs.channels import FlightChannels
    from companion.logs.tick_wire import SETPOINT, TRACKING_ERROR, encode_ticks, pose_messages

    c, a = {}, 0
    for name, w in TICK_COLUMNS.items():
        c[name] = a if w == 1 else slice(a, a + w)
        a += w
    on = rows[:, c["streaming"]] > 0.5
    sub = rows[on]
    share = on.mean()  # setpoint messages per tick
    ctx = foxglove.Context()
    with tempfile.TemporaryDirectory() as d:
        writer = foxglove.open_mcap(Path(d) / "k.mcap", context=ctx)
        ch = FlightChannels(ctx)
        sdk_pose = foxglove.channels.PoseInFrameChannel("/sdk/pose", context=ctx)
        json_ch = foxglove.Channel("/json", context=ctx, message_encoding="json")

        def chunks(a):
            return [a[k : k + CHUNK] for k in range(0, len(a), CHUNK)]

        def pose_sdk():
            for r in rows.tolist():
                ns = int(r[0] * 1e9)
                m = fm.PoseInFrame(timestamp=fm.Timestamp(ns // 10**9, ns % 10**9), frame_id="ned", pose=fm.Pose(
                    position=fm.Vector3(x=r[1], y=r[2], z=r[3]),
                    orientation=fm.Quaternion(w=r[7], x=r[8], y=r[9], z=r[10])))
                sdk_pose.log(m, log_time=ns)

        def pose_numpy():
            for ck in chunks(rows):
                ns = (ck[:, 0] * 1e9).astype(np.int64).tolist()
                for m, n in zip(pose_messages(ns, ck[:, c["position"]], ck[:, c["q"]]), ns):
                    ch.pose.log_bytes(m, n)

        def json_of(names, fmt, data):
            enc = _json_format(names, fmt)
            return lambda: [json_ch.log(enc(r), log_time=k) for k, r in enumerate(data.tolist())]

        def fixed(message, data):
            def run():
                for ck in chunks(data):
                    cols = {k: ck[:, c[k]] for k in ("thrust", "hover_thrust", "u_des", "position_error",
                                                    "target_position", "gamma", "gamma_max")}
                    cols.update(roll=ck[:, c["rpy"]][:, 0], pitch=ck[:, c["rpy"]][:, 1], yaw=ck[:, c["rpy"]][:, 2])
                    for k, m in enumerate(message.encode(cols)):
                        ch.setpoint.log_bytes(m, k)
            return run

        def ticks_batch():
            for k, ck in enumerate(chunks(rows)):
                ch.tick.log_bytes(encode_ticks(ck), k)

        sp = ("roll", "pitch", "yaw", "thrust", "hover_thrust", "u_des")
        sp_rows = sub.copy()
        # roll, pitch, yaw as the JSON text named them: the rpy column's three values
        cases = [
            ("/vehicle/pose PoseInFrame, SDK objects, one a tick", pose_sdk, 1.0),
            ("/vehicle/pose PoseInFrame, numpy bytes per chunk", pose_numpy, 1.0),
            ("/companion/tick JSON text, %r floats, one a tick", json_of(list(TICK_COLUMNS), "%r", rows), 1.0),
            ("/companion/tick JSON text, %.9g floats, one a tick", json_of(list(TICK_COLUMNS), "%.9g", rows), 1.0),
            ("/companion/tick protobuf companion.Ticks, one per chunk", ticks_batch, 1.0),
            ("/setpoint JSON text, %r floats", json_of(["rpy", "thrust", "hover_thrust", "u_des"], "%r", sp_rows), share),
            ("/setpoint JSON text, %.7g floats", json_of(["rpy", "thrust", "hover_thrust", "u_des"], "%.7g", sp_rows),
             share),
            ("/setpoint protobuf, numpy bytes per chunk", fixed(SETPOINT, sub), share),
            ("/tracking/error protobuf, numpy bytes per chunk", fixed(TRACKING_ERROR, sub), share),
        ]
        del sp
        out = []
        for label, run, per_tick in cases:
            best = float("inf")
            for _ in range(repeat):
                t0 = time.process_time()
                run()
                best = min(best, time.process_time() - t0)
            n = len(rows) if per_tick == 1.0 else len(sub)
            out.append((label, best / max(n, 1) * 1e6 * per_tick))
        writer.close()
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("ticks", type=Path)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--kinds", action="store_true", help="also time each per-tick message kind alone")
    args = ap.parse_args(argv)
    rows = load_rows(args.ticks)
    maps = load_maps(args.ticks)
    import companion.logs.mcap as m

    print(f"{len(rows)} rows of {args.ticks}, {len(maps)} map(s); writer of {Path(m.__file__).parent.parent.parent}")

    def best(**kw):
        return min((writer_cpu(rows, **kw) for _ in range(args.repeat)), key=lambda r: r[0])

    total, size = best()
    print(f"writer, per-tick channels only (no map), zstd: {total:6.1f} us/tick, {size / len(rows):.0f} B/tick")
    if maps:
        total, size = best(maps=maps)
        print(f"writer, all channels with the flight's map(s), zstd: {total:6.1f} us/tick, {size / len(rows):.0f} B/tick")
    if "compression" in inspect.signature(McapLog).parameters:
        for comp in ("lz4", "none"):
            cpu, size = best(compression=comp, maps=maps)
            print(f"  compression {comp:5s}: {cpu:6.1f} us/tick, {size / len(rows):.0f} B/tick")
    if args.kinds:
        print("per message kind, CPU per tick (writing included; setpoint kinds weighted by the streaming share):")
        for label, us in kinds(rows, args.repeat):
            print(f"  {label:58s} {us:6.2f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
