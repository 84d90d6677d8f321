"""The ``sitl-stub`` launcher: bad input exits 2 with one line, signals stop it cleanly."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from mavwire.errors import UrlError
from sitl_stub.urls import resolve_endpoint

pytestmark = pytest.mark.timeout(60)


def _run(*args, timeout=30):
    return subprocess.run([sys.executable, "-m", "sitl_stub.cli", *args], capture_output=True,
                          text=True, timeout=timeout)


@pytest.mark.parametrize("args, needle", [
    (["--config", "/no/such.yaml"], "no such config file"),
    (["--speed", "0"], "--speed must be positive"),
    (["--instance", "x"], "--instance must be an integer"),
    (["--url", "tcp://1.2.3.4:5"], "unsupported URL"),
    (["--url", "udp://:99999"], "outside 0..65535"),
    (["--log", "/no/such/dir/x.npz"], "does not exist"),
    (["--log", "x.txt"], ".npz or .csv"),
])
def test_bad_input_exits_2_with_one_line(args, needle):
    r = _run(*args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], r.stderr


def test_bad_config_key_and_signing_key(tmp_path):
    cfg = tmp_path / "v.yaml"
    cfg.write_text("vehicle:\n  mass_kg: heavy\n")
    r = _run("--config", str(cfg))
    assert r.returncode == 2 and "vehicle.mass_kg" in r.stderr and len(r.stderr.splitlines()) == 1
    key = tmp_path / "key"
    key.write_text("not a key")
    r = _run("--signing-key", str(key))
    assert r.returncode == 2 and "signing key" in r.stderr


def test_sigterm_stops_cleanly_and_writes_the_log(tmp_path):
    log = tmp_path / "truth.csv"
    proc = subprocess.Popen([sys.executable, "-m", "sitl_stub.cli", "--url", "udp://127.0.0.1:0",
                             "--speed", "10", "--log", str(log)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        first = proc.stdout.readline()
        assert "listening udp 127.0.0.1:" in first and "sending to 127.0.0.1:14540" in first
        time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "stopped at t=" in out
    text = log.read_text().splitlines()
    header = next(i for i, l in enumerate(text) if not l.startswith("#"))
    data = np.loadtxt(text[header + 1:], delimiter=",")
    assert data.shape[1] == 22 and data[-1, 0] > 1.0        # ~5 s sim at 10x in 0.5 s
    assert np.allclose(data[:, 3], -0.05, atol=0.01)          # resting on the ground


def test_duration_runs_and_exits_0():
    r = _run("--url", "udp://127.0.0.1:0", "--speed", "inf", "--duration", "3")
    assert r.returncode == 0, r.stderr
    assert "stopped at t=3" in r.stdout


def test_url_forms():
    assert resolve_endpoint(None, 2) == ("0.0.0.0", 14582, ("127.0.0.1", 14542))
    assert resolve_endpoint("udp://:14590", 0) == ("0.0.0.0", 14590, ("127.0.0.1", 14540))
    assert resolve_endpoint("udpin://127.0.0.1:1234")[:2] == ("127.0.0.1", 1234)
    assert resolve_endpoint("udpout://127.0.0.1:14541", 1) == ("0.0.0.0", 14581, ("127.0.0.1", 14541))
    assert resolve_endpoint("udp:0.0.0.0:14600")[:2] == ("0.0.0.0", 14600)
    assert resolve_endpoint("udpout:localhost:5000")[2] == ("127.0.0.1", 5000)
    with pytest.raises(UrlError):
        resolve_endpoint("udp://:x")
    with pytest.raises(UrlError):
        resolve_endpoint("udpout://127.0.0.1:0")


@pytest.mark.timeout(120)
def test_bench_quick_prints_the_figures():
    r = _run("--bench", "--quick", timeout=110)
    assert r.returncode == 0, r.stderr
    for needle in ("raw mj_step rate", "hover hold", "roll step", "RTF no client",
                   "RTF lockstep", "--speed 20"):
        assert needle in r.stdout
    assert "failed" not in r.stdout
