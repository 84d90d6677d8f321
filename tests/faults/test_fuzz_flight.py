"""Fuzz during a flight: 100,000 random and mutated MAVLink frames into each receive path.

While the companion flies test1_circle, the fault proxy injects seeded hostile datagrams (1..10
frames each: random bytes, bit flips, truncation, length-byte changes, CRC damage, bad incompat
flags, MAVLink 1 frames, and frames re-packed with a valid CRC that must still be refused:
foreign system ids and targets, NaN / inf fields, stale timestamps, oversized payloads) into the
link in both directions, at a bounded rate: 100,000 frames to the stub and 100,000 to the
companion. No exception escapes either process and the mission completes: exit 0, landed,
disarmed (the tracking RMSE is printed).
"""

from __future__ import annotations

import pytest

from testkit.bench.faults import COMPANION_DROPS, FUZZ_SPEED, FUZZ_STUB, STUB_DROPS, fly
from testkit.spoofer import Fuzzer

from .conftest import DURATION_S

COUNT = 100_000


@pytest.mark.timeout(180)
def test_fuzz_both_receive_paths_during_a_flight(tmp_path, clean_run):
    # at most 5000 datagrams/s each way, 1..10 frames each (~20k datagrams each way, ~4-5 s)
    fuzzer = Fuzzer(None, count=COUNT, rate_hz=5_000.0, seed=11, max_frames=10)

    def fuzz(flight):
        fuzzer.inject = flight.proxy.inject
        fuzzer.can_send = lambda d: d == "up" or flight.proxy.client is not None
        fuzzer.start()
        assert fuzzer.done.wait(120.0)
        flight.notes["alive_when_done"] = flight.companion.proc.poll() is None
        flight.notes["proxy_when_done"] = flight.proxy.snapshot()

    # the fuzz starts before the companion has heard the autopilot: it is told which system the
    # autopilot is (otherwise the first HEARTBEAT claiming to be an autopilot wins, fuzz or not)
    run = fly("fuzz", tmp_path / "fuzz", speed=FUZZ_SPEED, duration_s=DURATION_S, action=fuzz,
              companion_config={"link": {"target_system": 1}}, stub_config=FUZZ_STUB)
    # exactly COUNT frames each way, all sent while the companion flew
    assert dict(fuzzer.sent) == {"up": COUNT, "down": COUNT} and not fuzzer.failed
    assert run.notes["alive_when_done"], run.explain()
    injected = run.notes["proxy_when_done"]
    assert injected["up"]["injected"] == fuzzer.datagrams["up"]
    assert injected["down"]["injected"] == fuzzer.datagrams["down"]
    # the mission completed
    assert run.returncode == 0, run.explain()
    assert run.landed and run.disarmed and run.report["landed"] and run.report["disarmed"]
    assert run.report["failsafes"] == [] and run.report["error"] is None
    # (the tracking is a figure, not a goal here: a flood that makes the kernel drop genuine
    # datagrams costs lockstep waits, and the vehicle flies on at 20x meanwhile)
    assert run.rmse_m is not None and run.report["tracking_rmse_m"] <= 0.1, run.rmse_m
    # no exception escaped: none logged by the companion, its handlers never failed
    assert "Traceback" not in run.stderr, run.stderr[-2000:]
    link = run.report["link"]
    assert link["link"].get("handler_errors", 0) == 0 and link["link"].get("observer_errors", 0) == 0
    # ... and the hostile frames were seen and refused on both sides
    refused_companion = sum(v for k, v in link["dropped"].items() if k in COMPANION_DROPS)
    refused_stub = sum(run.stub_counters.get(k, 0) for k in STUB_DROPS)
    # (a process busy or stalled on a loaded host lets its socket buffer overflow: the kernel
    # then drops datagrams before they reach the parser, so these are lower bounds, printed)
    assert link["link"]["rx_datagrams"] >= 0.5 * fuzzer.datagrams["down"]
    assert refused_companion >= 0.5 * COUNT, link["dropped"]
    assert refused_stub >= 0.5 * COUNT, run.stub_counters
    stub_seen = run.stub_counters["frames"] + run.stub_counters["malformed"]
    assert stub_seen >= 0.5 * COUNT
    stub_out = (run.log_dir / "stub.out").read_text()
    assert "Traceback" not in stub_out and "error" not in stub_out.lower(), stub_out
    print(f"\nfuzz: {COUNT} frames each way in {fuzzer.datagrams['up']} + {fuzzer.datagrams['down']} datagrams "
          f"over {fuzzer.finished_at - fuzzer.started_at:.1f} s; companion received {link['link']['rx_datagrams']} "
          f"datagrams, refused {refused_companion} frames/byte runs; stub parsed {stub_seen} frames/byte runs, "
          f"refused {refused_stub}; RMSE {run.rmse_m:.4f} m (clean {clean_run.rmse_m:.4f} m)")
