"""Every file of the bad-file corpus (tests/data/bad/) is refused at the edge.

`companion run` with a bad map, config, scenario or signing key file exits 2 with exactly one
line on stderr that names the file and the problem, no traceback, and sends nothing to the
vehicle: the URL points at a UDP socket of the test, which must receive nothing.
"""

from __future__ import annotations

import select
import socket
import subprocess
from pathlib import Path

import pytest

from companion.cli import main
from testkit.launch import script

BAD = Path(__file__).resolve().parents[1] / "data" / "bad"
CASES = sorted(p.name for p in BAD.iterdir() if p.is_file())
REFERS_TO = {"scenario_missing_map.yaml": "no_such_map.yaml"}


def _args(name: str, url: str, log_dir: Path) -> list[str]:
    path = str(BAD / name)
    base = ["run", "--url", url, "--log-dir", str(log_dir), "--quiet"]
    if name.startswith("map_"):
        return base + ["--map", path]
    if name.startswith("config_"):
        return base + ["--config", path]
    if name.startswith("scenario_"):
        return base + ["--scenario", path]
    if name.startswith("key_"):
        return base + ["--signing-key", path]
    raise AssertionError(f"corpus file {name} has no known prefix")


@pytest.fixture(scope="module")
def vehicle_socket():
    """A UDP socket standing in for the vehicle: nothing may ever arrive on it."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.setblocking(False)
    yield s
    ready, _, _ = select.select([s], [], [], 0.2)
    assert not ready, "a bad input made the companion send something to the vehicle"
    s.close()


def test_corpus_is_big_enough():
    kinds = {n.split("_", 1)[0] for n in CASES}
    assert len(CASES) >= 20 and {"map", "config", "scenario", "key"} <= kinds


def _check_one_line(name: str, code: int, out: str, err: str) -> str:
    assert code == 2, f"{name}: exit {code}\n{err}"
    lines = err.splitlines()
    assert len(lines) == 1, f"{name}: expected one line on stderr, got:\n{err}"
    line = lines[0]
    assert "Traceback" not in err and "Error:" not in line.split("error:", 1)[0]
    assert line.startswith("companion: error: ")
    named = REFERS_TO.get(name, name)  # a scenario naming a missing map: the map is named
    assert named in line, f"{name}: the message does not name the file: {line}"
    assert len(line.split(named, 1)[1].strip(" :")) >= 5, f"{name}: no problem stated: {line}"
    return line


@pytest.mark.timeout(60)
@pytest.mark.parametrize("name", CASES)
def test_bad_file_exits_2_with_one_line_and_sends_nothing(name, vehicle_socket, capsys, tmp_path):
    port = vehicle_socket.getsockname()[1]
    code = main(_args(name, f"udpout://127.0.0.1:{port}", tmp_path / "log"))
    captured = capsys.readouterr()
    _check_one_line(name, code, captured.out, captured.err)
    assert captured.out == "", f"{name}: printed {captured.out!r}"
    assert not (tmp_path / "log").exists(), f"{name}: a flight log was started"
    try:
        data = vehicle_socket.recv(65535)
    except BlockingIOError:
        data = None
    assert data is None, f"{name}: something was sent to the vehicle: {data[:40]!r}"


@pytest.mark.timeout(60)
@pytest.mark.parametrize("name", ["map_binary_garbage.yaml", "config_nan.yaml", "key_short.key"])
def test_bad_file_as_a_real_process(name, tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        proc = subprocess.run(script("companion") + _args(name, f"udpout://127.0.0.1:{port}", tmp_path / "log"),
                              capture_output=True, text=True, timeout=50, stdin=subprocess.DEVNULL)
        ready, _, _ = select.select([s], [], [], 0.2)
        assert not ready, f"{name}: something was sent to the vehicle"
    _check_one_line(name, proc.returncode, proc.stdout, proc.stderr)
