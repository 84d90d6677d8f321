"""A hostile-input corpus for ``companion plan`` and ``companion run`` (issue 14).

Each ``Case`` is a set of files to create in a fresh folder (bytes, text, or a special file:
FIFO, folder, sparse file, symlink loop), the command line that uses them (``{dir}`` is the
folder, ``{url}`` a UDP URL nobody answers), and the texts the one stderr line must contain
(the file's name and, for a config value, the key). ``run_case`` runs the command in-process
and ``judge`` says whether it was refused cleanly: exit 2, one line starting with
``companion: error:``, naming the file (and key), no traceback, nothing printed on stdout,
no flight log started. ``run`` must refuse before the link opens, so nothing can fly.
Generated cases (``testkit.hostile_generated``) may be valid maps, and ``plan`` may then
accept them (exit 0), which is also a clean outcome (``Case.may_accept``).
"""

from __future__ import annotations

import contextlib
import io
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Case", "Outcome", "FIFO", "FOLDER", "LOOP", "Sparse", "corpus",
           "materialize", "run_case", "judge", "entry", "npy_bytes"]

FIFO, FOLDER, LOOP = "<fifo>", "<folder>", "<symlink loop>"


@dataclass(frozen=True)
class Sparse:
    """A sparse file of ``size`` bytes (nothing written to disk)."""

    size: int


@dataclass(frozen=True)
class Case:
    cls: str
    name: str
    files: tuple  # ((file name, bytes | str | FIFO | FOLDER | LOOP | Sparse), ...)
    argv: tuple  # command line; "{dir}" and "{url}" are filled in
    expect: tuple = ()  # texts the stderr line must hold ("{dir}" filled in)
    may_accept: bool = False  # generated input that may be a valid map (plan exits 0)


@dataclass
class Outcome:
    code: int | None
    stdout: str
    stderr: str
    seconds: float
    crash: str | None = None  # an exception that escaped main (a traceback)


# ------------------------------------------------------------------------------ the building blocks
GOOD_MAP = ("type: gaussian_mixture\nbounds: [-10, 10, -10, 10]\ncomponents:\n"
            "  - {weight: 0.5, mean: [3.0, -2.0], std: [1.0, 2.0]}\n"
            "  - {weight: 0.5, mean: [-4.0, 5.0], cov: [[2.0, 0.5], [0.5, 1.0]]}\n")
LAUGHS = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{c}: &{c} [{', '.join(['*' + p] * 10)}]\n" for p, c in zip("abcdefgh", "bcdefghi"))
YAML_BOMBS = {
    "billion_laughs": LAUGHS,
    "deep_flow_5000": "[" * 5000 + "]" * 5000 + "\n",
    "deep_block_200": "".join(" " * (2 * i) + f"k{i}:\n" for i in range(200)) + " " * 400 + "v: 1\n",
    "many_aliases": "a: &a [1]\nb: [" + ", ".join(["*a"] * 500) + "]\n",
    "recursive_alias": "a: &a [*a]\n",
    "huge_int": "x: " + "9" * 200_000 + "\n",
    "python_tag": "!!python/object/apply:os.system ['true']\n",
    "binary_nul": "\x00\x01\x02garbage\n",
    "not_utf8": b"\xff\xfe\xfa bounds: [1, 2]\n",
    "unclosed": "{{{ [[[ not yaml\n",
    "tab_indent": "a:\n\tb: 1\n",
    "long_key": "k" * 100_000 + ": 1\n",
    "empty": "",
    "only_comment": "# nothing here\n",
    "list_doc": "- 1\n- 2\n",
    "two_docs": "a: 1\n---\nb: 2\n",
}
FILE_KINDS = {"fifo": FIFO, "folder": FOLDER, "symlink_loop": LOOP, "sparse_1GB": Sparse(1 << 30)}


def _mix(components: str, bounds: str = "[-10, 10, -10, 10]") -> str:
    return f"type: gaussian_mixture\nbounds: {bounds}\ncomponents:\n{components}"


BAD_MIXTURES = {
    "weights_overflow": _mix("  - {weight: 1e308, mean: [0, 0], std: [1, 1]}\n  - {weight: 1e308, mean: [1, 0], std: [1, 1]}\n"),
    "std_1e-160": _mix("  - {weight: 1, mean: [0, 0], std: [1e-160, 1]}\n"),
    "std_1e-80": _mix("  - {weight: 1, mean: [0, 0], std: [1.0e-80, 1.0e-80]}\n"),
    "singular_cov": _mix("  - {weight: 1, mean: [0, 0], cov: [[1, 1], [1, 1]]}\n"),
    "near_singular_cov": _mix("  - {weight: 1, mean: [0, 0], cov: [[1, 0.99999999999999], [0.99999999999999, 1]]}\n"),
    "negative_cov": _mix("  - {weight: 1, mean: [0, 0], cov: [[-1, 0], [0, -1]]}\n"),
    "asymmetric_cov": _mix("  - {weight: 1, mean: [0, 0], cov: [[1, 0.5], [0, 1]]}\n"),
    "mass_outside": _mix("  - {weight: 1, mean: [500, 500], std: [1, 1]}\n"),
    "tiny_std_huge_weight": _mix("  - {weight: 1e300, mean: [0, 0], std: [1e-3, 1e-3]}\n"),
    "huge_bounds": _mix("  - {weight: 1, mean: [0, 0], std: [1, 1]}\n", "[-1e300, 1e300, -1e300, 1e300]"),
    "inf_bounds": _mix("  - {weight: 1, mean: [0, 0], std: [1, 1]}\n", "[-.inf, 10, -10, 10]"),
    "nan_weight": _mix("  - {weight: .nan, mean: [0, 0], std: [1, 1]}\n"),
    "inf_mean": _mix("  - {weight: 1, mean: [.inf, 0], std: [1, 1]}\n"),
    "string_bounds": _mix("  - {weight: 1, mean: [0, 0], std: [1, 1]}\n", "[a, b, c, d]"),
    "bounds_mapping": _mix("  - {weight: 1, mean: [0, 0], std: [1, 1]}\n", "{n: 1}"),
    "inverted_bounds": _mix("  - {weight: 1, mean: [0, 0], std: [1, 1]}\n", "[10, -10, 10, -10]"),
    "zero_weights": _mix("  - {weight: 0, mean: [0, 0], std: [1, 1]}\n"),
    "component_list": _mix("  - [1, 2, 3]\n"),
    "mean_mapping": _mix("  - {weight: 1, mean: {a: 1}, std: [1, 1]}\n"),
    "bool_weight": _mix("  - {weight: true, mean: [0, 0], std: [1, 1]}\n"),
    "too_many_components": _mix("".join(f"  - {{weight: 1, mean: [{i % 17 - 8}, {i % 13 - 6}], std: [1, 1]}}\n"
                                        for i in range(10_001))),
    "components_not_list": "type: gaussian_mixture\ncomponents: 7\n",
    "type_unknown": "type: spline\n",
    "grid_file_fifo": "type: grid\nfile: g.npy\nbounds: [0, 1, 0, 1]\n",
}


def npy_bytes(arr) -> bytes:
    buf = io.BytesIO()
    np.save(buf, arr, allow_pickle=False)
    return buf.getvalue()


def _npz(**arrays) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def _npy_header(shape, descr="<f8") -> bytes:
    header = repr({"descr": descr, "fortran_order": False, "shape": tuple(shape)}).encode()
    header += b" " * (63 - (len(header) + 10) % 64) + b"\n"
    return b"\x93NUMPY\x01\x00" + len(header).to_bytes(2, "little") + header


def _zip_bomb() -> bytes:
    import zipfile

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("values.npy", b"\0" * (450 << 20))
    return buf.getvalue()


B8 = np.array([0.0, 7.0, 0.0, 7.0])


def bad_grids() -> dict[str, tuple[str, bytes | str]]:
    """name -> (file name, content) of grids that must be refused."""
    ones = np.ones((8, 8))
    return {
        "complex_npz": ("g.npz", _npz(values=ones * (1 + 1j), bounds=B8)),
        "strings_npz": ("g.npz", _npz(values=np.array([["a"] * 8] * 8), bounds=B8)),
        "bool_npz": ("g.npz", _npz(values=ones > 0, bounds=B8)),
        "structured_npz": ("g.npz", _npz(values=np.zeros((8, 8), dtype=[("a", float), ("b", "i4")]), bounds=B8)),
        "string_bounds_npz": ("g.npz", _npz(values=ones, bounds=np.array(["0", "7", "0", "7"]))),
        "bounds_3_npz": ("g.npz", _npz(values=ones, bounds=np.array([0.0, 7.0, 0.0]))),
        "nan_npz": ("g.npz", _npz(values=np.where(np.eye(8) > 0, np.nan, 1.0), bounds=B8)),
        "overflow_npz": ("g.npz", _npz(values=np.full((8, 8), 1e308), bounds=B8)),
        "negative_npz": ("g.npz", _npz(values=-ones, bounds=B8)),
        "zero_npz": ("g.npz", _npz(values=0 * ones, bounds=B8)),
        "3d_npz": ("g.npz", _npz(values=np.ones((4, 4, 4)), bounds=B8)),
        "tiny_npz": ("g.npz", _npz(values=np.ones((2, 2)), bounds=B8)),
        "nonsquare_npz": ("g.npz", _npz(values=ones, bounds=np.array([0.0, 7.0, 0.0, 70.0]))),
        "zip_bomb_npz": ("g.npz", _zip_bomb()),
        "garbage_npz": ("g.npz", b"PK\x03\x04" + np.random.default_rng(3).bytes(64)),
        "many_members_npz": ("g.npz", _npz(values=ones, bounds=B8, **{f"x{i}": ones for i in range(10)})),
        "huge_header_npy": ("g.npy", _npy_header((100_000, 100_000))),
        "truncated_npy": ("g.npy", npy_bytes(ones)[:-40]),
        "complex_npy": ("g.npy", npy_bytes(ones.astype(complex))),
        "strings_npy": ("g.npy", npy_bytes(np.array([["ab"] * 8] * 8))),
        "object_header_npy": ("g.npy", _npy_header((8, 8), "|O") + b"\0" * 512),
        "bad_descr_npy": ("g.npy", _npy_header((8, 8), "<z9") + b"\0" * 512),
        "garbage_npy": ("g.npy", b"\x93NUMPY" + np.random.default_rng(4).bytes(100)),
        "inf_csv": ("g.csv", "# bounds: 0, 3, 0, 3\n" + "1,2,inf,4\n" * 4),
        "text_csv": ("g.csv", "# bounds: 0, 3, 0, 3\n" + "a,b,c,d\n" * 4),
        "ragged_csv": ("g.csv", "# bounds: 0, 3, 0, 3\n1,2,3,4\n1,2\n1,2,3,4\n1,2,3,4\n"),
        "nul_csv": ("g.csv", "# bounds: 0, 3, 0, 3\n" + "1,2,3,4\x00\n" * 4),
        "string_bounds_csv": ("g.csv", "# bounds: a, b, c, d\n" + "1,2,3,4\n" * 4),
    }


CONFIG_VALUES = [  # (yaml text, key the message must name)
    ("mission: {duration_s: 0}", "mission.duration_s"), ("mission: {duration_s: 1.0e12}", "mission.duration_s"),
    ("mission: {duration_s: -5}", "mission.duration_s"), ("mission: {duration_s: .nan}", "mission.duration_s"),
    ("mission: {duration_s: .inf}", "mission.duration_s"), ("mission: {duration_s: soon}", "mission.duration_s"),
    ("mission: {altitude_m: 0}", "mission.altitude_m"), ("mission: {altitude_m: 1e6}", "mission.altitude_m"),
    ("mission: {start_mode: parachute}", "mission.start_mode"), ("mission: {takeoff_timeout_s: 0}", "mission.takeoff_timeout_s"),
    ("mission: {land_timeout_s: 0}", "mission.land_timeout_s"), ("mission: {map_poll_period_s: 0}", "mission.map_poll_period_s"),
    ("planner: {sensor_radius_m: 0}", "planner.sensor_radius_m"), ("planner: {sensor_radius_m: 1.0e9}", "planner.sensor_radius_m"),
    ("planner: {method: Magic}", "planner.method"), ("planner: {max_iter: 0}", "planner.max_iter"),
    ("planner: {max_iter: 1.0e15}", "planner.max_iter"), ("planner: {fit_cell_m: 0}", "planner.fit_cell_m"),
    ("planner: {spiral_speed: 0}", "planner.spiral_speed"), ("planner: {mode: [a, b]}", "planner.mode"),
    ("link: {pose_timeout_s: 0}", "link.pose_timeout_s"), ("link: {heartbeat_timeout_s: 0}", "link.heartbeat_timeout_s"),
    ("link: {connect_timeout_s: 0}", "link.connect_timeout_s"), ("link: {system_id: 0}", "link.system_id"),
    ("link: {system_id: 300}", "link.system_id"), ("link: {backend: carrier_pigeon}", "link.backend"),
    ("follower: {v_des: 0}", "follower.v_des"), ("follower: {v_des: 1e9}", "follower.v_des"),
    ("follower: {kp: [1, 2]}", "follower.kp"), ("follower: {kp: " + "[1, " * 40 + "]" * 40 + "}", "follower.kp"),
    ("follower: {thrust_min: 0.9, thrust_max: 0.1}", "follower.thrust_min"), ("follower: {max_tilt_deg: 95}", "follower.max_tilt_deg"),
    ("vehicle: {mass_kg: 0}", "vehicle.mass_kg"), ("vehicle: {hover_thrust: 0}", "vehicle.hover_thrust"),
    ("vehicle: {hover_thrust: 1.5}", "vehicle.hover_thrust"), ("maps: {max_components: 0}", "maps.max_components"),
    ("maps: {parse_timeout_s: 0}", "maps.parse_timeout_s"), ("mision: {duration_s: 10}", "mision"),
    ("planner: {sensor_radius: 1}", "planner.sensor_radius"), ("planner: 5", "planner"),
]
SCENARIOS = [  # (yaml text, expected text)
    ("map: m.yaml\nstart: [100, 100]\n", "outside the map bounds"), ("map: m.yaml\nstart: [.nan, 0]\n", "start"),
    ("map: m.yaml\nstart: [a, b]\n", "start"), ("map: m.yaml\nstart: [1, 2, 3]\n", "start"),
    ("map: nothere.yaml\n", "nothere.yaml"), ("map: sub\n", "sub"), ("map: 5\n", "map"),
    ("map: bad.yaml\n", "bad.yaml"), ("waypoints: [[0, 0], [.inf, 1]]\n", "waypoints[1]"),
    ("waypoints: [1, 2, 3]\n", "waypoints[0]"), ("waypoints: []\n", "waypoints"),
    ("random_map: {seed: -1}\n", "random_map.seed"), ("random_map: {components: 0}\n", "random_map.components"),
    ("random_map: {components: 1000000}\n", "random_map.components"), ("random_map: {bounds: [a, b, c, d]}\n", "random_map.bounds"),
    ("random_map: {bounds: [500, 600, 500, 600]}\n", "random_map.bounds"), ("random_map: {seed: 1, colour: red}\n", "colour"),
    ("map: m.yaml\ncompanion: {mission: {duration_s: 0}}\n", "mission.duration_s"),
    ("map: m.yaml\ncompanion: {link: {pose_timeout_s: 0}}\n", "link.pose_timeout_s"),
    ("map: m.yaml\ncompanion: 3\n", "companion"), ("map: m.yaml\nwaypoints: [[0, 0]]\n", "exactly one"),
    ("map: m.yaml\nname: [1]\n", "name"), ("mapp: m.yaml\n", "mapp"),
    ("map: m.yaml\nstart: " + "[" * 3000 + "]" * 3000 + "\n", "nested deeper"),
]
CLI = [  # (argv after the command, expected text) for run (r) or plan (p)
    ("r", ["--start", "nan,1"], "--start"), ("r", ["--start", "1"], "--start"), ("r", ["--start", "a,b"], "--start"),
    ("r", ["--start", "1e400,0"], "--start"), ("r", ["--start", "100,100"], "outside"), ("r", ["--duration", "0"], "--duration"),
    ("r", ["--duration", "-1"], "--duration"), ("r", ["--duration", "nan"], "--duration"), ("r", ["--duration", "inf"], "--duration"),
    ("r", ["--backend", "telepathy"], "--backend"), ("r", ["--map", "{dir}/none.yaml"], "none.yaml"),
    ("r", ["--config", "{dir}/none.yaml"], "none.yaml"), ("r", ["--scenario", "{dir}/none.yaml"], "none.yaml"),
    ("r", ["--url", "bogus://x"], "bogus://x"), ("r", ["--url", "udp://:99999"], "99999"),
    ("r", ["--log-dir", "{dir}/m.yaml"], "--log-dir"), ("r", ["--estimator", "--scenario", "{dir}/wp.yaml"], "--estimator"),
    ("p", ["--budget", "-1"], "--budget"), ("p", ["--budget", "nan"], "--budget"), ("p", ["--budget", "0"], "--budget"),
    ("p", ["--start", "1,2,3"], "--start"), ("p", ["--start", "99,99"], "--start"), ("p", ["--mode", "random"], "--mode"),
    ("p", ["--map", "{dir}/none.yaml"], "none.yaml"), ("p", ["--out", "{dir}/m.yaml/x"], "--out"),
]


def entry(kind: str, path: str, cmd: str) -> tuple:
    if cmd == "plan":
        opt = {"map": "--map", "config": "--config"}[kind]
        return ("plan", opt, path, "--out", "{dir}/out", "--budget", "5", "--quiet")
    opt = {"map": "--map", "config": "--config", "scenario": "--scenario"}[kind]
    return ("run", "--url", "{url}", opt, path, "--log-dir", "{dir}/log", "--quiet")


def corpus() -> list[Case]:
    """Every hand-written case (see the module docstring)."""
    cases: list[Case] = []
    for name, text in YAML_BOMBS.items():
        for kind, fname in (("map", "m.yaml"), ("config", "c.yaml"), ("scenario", "s.yaml")):
            if kind == "config" and name in ("empty", "only_comment"):
                continue  # an empty config is valid: every key is optional
            for cmd in (("plan", "run") if kind != "scenario" else ("run",)):
                cases.append(Case(f"yaml/{kind}", f"{name}-{kind}-{cmd}", ((fname, text),),
                                  entry(kind, "{dir}/" + fname, cmd), (fname,)))
    for name, special in FILE_KINDS.items():
        for kind, fname in (("map", "m.yaml"), ("config", "c.yaml"), ("scenario", "s.yaml")):
            for cmd in (("plan", "run") if kind != "scenario" else ("run",)):
                cases.append(Case("file type", f"{name}-{kind}-{cmd}", ((fname, special),),
                                  entry(kind, "{dir}/" + fname, cmd), (fname,)))
    extra = (("g.npy", FIFO),)
    for name, text in BAD_MIXTURES.items():
        for cmd in ("plan", "run"):
            cases.append(Case("map numerics", f"{name}-{cmd}", (("m.yaml", text),) + extra,
                              entry("map", "{dir}/m.yaml", cmd), ("m.yaml", "g.npy") if "fifo" in name else ("m.yaml",)))
    for name, (fname, data) in bad_grids().items():
        side = (("g.yaml", "bounds: [0, 7, 0, 7]\n"),) if fname.endswith(".npy") else ()
        for cmd in ("plan", "run"):
            cases.append(Case("grid arrays", f"{name}-{cmd}", ((fname, data),) + side,
                              entry("map", "{dir}/" + fname, cmd), (fname,)))
    for i, (text, key) in enumerate(CONFIG_VALUES):
        for cmd in ("plan", "run"):
            cases.append(Case("config values", f"config{i:02d}-{key}-{cmd}", (("c.yaml", text + "\n"),),
                              entry("config", "{dir}/c.yaml", cmd), ("c.yaml", key)))
    for i, (text, expect) in enumerate(SCENARIOS):
        files = (("s.yaml", text), ("m.yaml", GOOD_MAP), ("bad.yaml", BAD_MIXTURES["singular_cov"]), ("sub", FOLDER))
        cases.append(Case("scenarios", f"scenario{i:02d}", files, entry("scenario", "{dir}/s.yaml", "run"),
                          ("s.yaml", expect)))
    for i, (cmd, args, expect) in enumerate(CLI):
        files = (("m.yaml", GOOD_MAP), ("wp.yaml", "waypoints: [[0, 0], [1, 1]]\n"))
        if cmd == "r":
            argv = ("run", "--url", "{url}", "--log-dir", "{dir}/log", "--quiet") + tuple(args)
            if "--map" not in args and "--scenario" not in args:
                argv += ("--map", "{dir}/m.yaml")
        else:
            argv = ("plan", "--out", "{dir}/out", "--quiet") + tuple(args)
            if "--map" not in args:
                argv += ("--map", "{dir}/m.yaml")
        cases.append(Case("cli arguments", f"cli{i:02d}-{'-'.join(args)[:30]}", files, argv, (expect,)))
    return cases


# ------------------------------------------------------------------------------- running a case
def materialize(case: Case, folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for name, content in case.files:
        p = folder / name
        if content == FIFO:
            os.mkfifo(p)
        elif content == FOLDER:
            p.mkdir()
        elif content == LOOP:
            p.symlink_to(p.name)
        elif isinstance(content, Sparse):
            with open(p, "wb") as f:
                f.truncate(content.size)
        else:
            p.write_bytes(content if isinstance(content, bytes) else content.encode("utf-8"))


def _fill(text: str, folder: Path, url: str) -> str:
    return text.replace("{dir}", str(folder)).replace("{url}", url)


def run_case(case: Case, folder: Path, url: str) -> Outcome:
    """Create the case's files in ``folder`` and run its command in-process."""
    from companion.cli import main

    materialize(case, folder)
    argv = [_fill(a, folder, url) for a in case.argv]
    out, err = io.StringIO(), io.StringIO()
    t0 = time.perf_counter()
    crash = None
    code = None
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse refusals
            code = exc.code if isinstance(exc.code, int) else 2
        except BaseException as exc:  # noqa: BLE001 - a traceback is what we are looking for
            crash = f"{type(exc).__name__}: {exc}"[:300]
    return Outcome(code, out.getvalue(), err.getvalue(), time.perf_counter() - t0, crash)


def judge(case: Case, outcome: Outcome, folder: Path) -> str | None:
    """None if the case was refused cleanly (or, for generated input, accepted by plan)."""
    if outcome.crash:
        return f"escaped: {outcome.crash}"
    if case.may_accept and outcome.code == 0 and case.argv[0] == "plan":
        return None
    if outcome.code != 2:
        return f"exit {outcome.code}"
    lines = outcome.stderr.splitlines()
    if len(lines) != 1:
        return f"{len(lines)} lines on stderr: {outcome.stderr[:300]!r}"
    line = lines[0]
    if not line.startswith("companion: error: ") and not line.startswith("companion "):
        return f"not a companion error line: {line[:200]}"
    if "Traceback" in outcome.stderr or len(line) > 500:
        return f"traceback or overlong line ({len(line)} chars)"
    for text in case.expect:
        want = _fill(text, folder, "")
        if want not in line:
            return f"does not name {want!r}: {line[:200]}"
    if outcome.stdout:
        return f"printed on stdout: {outcome.stdout[:100]!r}"
    if (folder / "log").exists():
        return "a flight log was started"
    return None
