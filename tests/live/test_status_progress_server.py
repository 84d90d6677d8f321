"""The status line, the progress bars and the live server's edges (issue 16)."""

from __future__ import annotations

import io
import socket
import time

import foxglove
import pytest

from companion.cli import main
from companion.errors import InputError
from companion.live.progress import steps, track
from companion.live.server import LiveServer, check_bind
from companion.live.status import LinkHealth, StatusLine, status_text
from companion.logs.live_state import LiveState


def test_status_text_says_each_thing_the_issue_lists():
    s = LiveState(t=30.0, phase="survey", survey_time_s=12.4, survey_left_s=77.6, waypoints=9, error_m=0.0123,
                  rmse_m=0.0145, score=0.2, score_total=0.2, failsafes=0)
    line = status_text(s, "survey", LinkHealth(0.01, 0.4))
    for part in ("survey", "78s left", "wp 9", "err 0.012 m", "rmse 0.015 m", "score 0.200", "link ok", "no failsafe"):
        assert part in line, (part, line)
    bad = status_text(LiveState(failsafes=1, last_failsafe="link lost"), "land", LinkHealth(3.0, float("inf")))
    assert "link STALE" in bad and "hb never" in bad and "FAILSAFE x1: link lost" in bad and "err - m" not in bad


def test_plain_lines_off_a_terminal_only_when_the_state_changes():
    out = io.StringIO()
    values = iter(["a", "a", "b"] + ["b"] * 100)
    with StatusLine(lambda: next(values), stream=out, tty=False, plain_period_s=0.02) as st:
        time.sleep(0.3)
    assert out.getvalue().splitlines()[:2] == ["status: a", "status: b"] and st.lines == 2


def test_on_a_terminal_a_rich_live_line_and_a_failing_reader_never_raises():
    out = io.StringIO()
    with StatusLine(lambda: 1 / 0, stream=out, tty=True, refresh_hz=50):
        time.sleep(0.1)
    assert "status unavailable (ZeroDivisionError)" in out.getvalue()


def test_progress_draws_only_on_a_terminal():
    quiet = io.StringIO()
    assert list(track(range(5), "cases", stream=quiet)) == [0, 1, 2, 3, 4]
    assert quiet.getvalue() == ""
    drawn = io.StringIO()
    assert list(track(range(3), "flights", stream=drawn, tty=True)) == [0, 1, 2]
    assert "flights" in drawn.getvalue() and "3/3" in drawn.getvalue()
    drawn = io.StringIO()
    with steps("report", 2, stream=drawn, tty=True) as st:
        st.advance()
        st.advance(description="figures")
    assert st.done == 2 and "2/2" in drawn.getvalue()


@pytest.mark.parametrize("host, port, key", [("example.org", 8765, "--live-host"), ("127.0.0.1", 70000, "--live-port"),
                                             ("127.0.0.1", -1, "--live-port"), ("1.2.3", 8765, "--live-host")])
def test_a_bad_bind_is_refused_naming_the_option(host, port, key):
    with pytest.raises(InputError, match=key):
        check_bind(host, port)


def test_companion_run_with_a_bad_live_port_exits_2_before_any_socket(tmp_path, capsys):
    assert main(["run", "--live", "--live-port", "99999", "--log-dir", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--live-port" in err[0]


def test_a_taken_port_is_refused_with_one_line_and_a_free_one_serves():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        with pytest.raises(InputError, match=f"--live-port {s.getsockname()[1]}"):
            LiveServer(foxglove.Context(), "127.0.0.1", s.getsockname()[1])
    server = LiveServer(foxglove.Context(), "127.0.0.1", 0)
    try:
        assert server.port > 0 and server.url == f"ws://127.0.0.1:{server.port}"
        with socket.create_connection(("127.0.0.1", server.port), timeout=2):
            pass
    finally:
        server.stop()
        server.stop()  # idempotent
