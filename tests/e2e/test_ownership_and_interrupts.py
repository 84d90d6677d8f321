"""Whose vehicle is it, and what Ctrl-C does (issue 14): processes over loopback UDP.

* a companion started against a vehicle already armed and in the air (left there by a
  companion killed with -9) refuses it: exit 2, one line on stderr, no command but the stream
  requests — unless ``--take-over``;
* Ctrl-C with no autopilot on the link ends the wait at once;
* a second Ctrl-C right after touchdown still leaves ``report.json``.
"""

from __future__ import annotations

import signal
import time

import pytest

from testkit.launch import CompanionProcess, StubProcess, free_udp_port


@pytest.mark.timeout(180)
def test_an_armed_airborne_vehicle_is_refused_unless_take_over(configs_dir, tmp_path):
    cfg = tmp_path / "high.yaml"
    cfg.write_text("mission: {altitude_m: 6.0}\n")  # high enough to be still up after a restart
    args = ["--map", str(configs_dir / "maps" / "default.yaml"), "--config", str(cfg)]
    with StubProcess(speed=1.0, lockstep=False) as stub:
        first = CompanionProcess(["--url", stub.companion_url, "--log-dir", str(tmp_path / "first")] + args)
        with first:
            assert first.wait_for_line("[phase] survey for", 90) is not None, first.stdout
            first.kill()  # the vehicle is left armed in the air, to its autopilot's failsafe
            first.wait(10)
        second = CompanionProcess(["--url", stub.companion_url, "--log-dir", str(tmp_path / "second")] + args)
        with second:
            code = second.wait(30)
        assert code == 2, second.stdout + second.stderr
        lines = [ln for ln in second.stderr_lines if ln.strip()]
        assert len(lines) == 1 and "--take-over" in lines[0], lines
        assert "arming" not in second.stdout and "landing" not in second.stdout


@pytest.mark.timeout(60)
def test_ctrl_c_with_no_autopilot_ends_the_wait_at_once(tmp_path):
    url = f"udpout://127.0.0.1:{free_udp_port()}"  # nobody there
    with CompanionProcess(["--url", url, "--log-dir", str(tmp_path / "nobody")]) as proc:
        assert proc.wait_for_line("[phase] connect", 30) is not None, proc.stdout + proc.stderr
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        code = proc.wait(10)
        waited = time.monotonic() - t0
    assert waited < 2.0, waited  # ~0.9 s measured alone; the slack is for a loaded machine
    assert "Traceback" not in proc.stderr
    assert code == 1
    assert "no autopilot found (interrupted)" in proc.stdout, proc.stdout


@pytest.mark.timeout(180)
def test_a_second_ctrl_c_after_touchdown_still_writes_the_report(configs_dir, tmp_path):
    scenario = configs_dir / "scenarios" / "test1_circle.yaml"
    with StubProcess(speed=5.0, lockstep=True) as stub:
        log_dir = tmp_path / "twice"
        with CompanionProcess(["--url", stub.companion_url, "--scenario", str(scenario),
                               "--log-dir", str(log_dir)]) as proc:
            assert proc.wait_for_line("[phase] survey for", 60) is not None, proc.stdout
            proc.send_signal(signal.SIGINT)
            assert proc.wait_for_line("landed and disarmed", 60) is not None, proc.stdout
            proc.send_signal(signal.SIGINT)
            code = proc.wait(60)
    assert (log_dir / "report.json").is_file(), proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    assert code == 0, proc.stdout + proc.stderr
