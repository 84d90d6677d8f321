"""MAVLink 2 signing across restarts (SPEC §9, issue 14): state beside the key, clock stamps."""

from __future__ import annotations

import json
import os
import socket

import pytest
from pymavlink.dialects.v20 import common as M

from mavwire.codec import MavlinkCodec
from mavwire.keys import load_key_file
from mavwire.signing import STAMPS_PER_S, Refusal, SigningConfig, signing_timestamp_now

T0 = 1_750_000_000.0      # a Unix time; the fake clocks start here


class FakeClock:
    def __init__(self, t: float = T0):
        self.t = t

    def __call__(self) -> float:
        return self.t


@pytest.fixture
def key_file(tmp_path):
    path = tmp_path / "link.key"
    path.write_text(os.urandom(32).hex() + "\n")
    os.chmod(path, 0o600)
    return path


def _pose(i: int):
    return M.MAVLink_local_position_ned_message(i, 1.0, 2.0, -3.0, 0.0, 0.0, 0.0)


def _stamp(frame: bytes) -> int:
    return int.from_bytes(frame[-12:-6], "little")


def _udp_pair():
    a = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    b = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    a.bind(("127.0.0.1", 0))
    b.bind(("127.0.0.1", 0))
    b.settimeout(2.0)
    return a, b


def test_replay_after_the_receiver_restarts_is_refused(key_file):
    """Frames captured off a socket, receiver restarted (same state file), replayed: refused,
    although they are well inside the fresh-stream window of the new receiver."""
    clock = FakeClock()
    key = load_key_file(key_file)
    vehicle = MavlinkCodec(1, 1, SigningConfig(key), signing_clock=clock)
    companion = MavlinkCodec(245, 191, SigningConfig(key), signing_clock=clock)
    tx, rx = _udp_pair()
    captured = []
    try:
        for i in range(20):
            tx.sendto(vehicle.encode(_pose(i)), rx.getsockname())
            data, _ = rx.recvfrom(2048)
            captured.append(data)
            assert len(companion.feed(data)) == 1
            clock.t += 0.02
    finally:
        tx.close()
        rx.close()
    companion.close()
    vehicle.close()
    clock.t += 1.0                      # restarted a second later: all within the 60 s window
    restarted = MavlinkCodec(245, 191, SigningConfig(load_key_file(key_file)), signing_clock=clock)
    for data in captured:
        assert restarted.feed(data) == []
    assert restarted.dropped[Refusal.REPLAYED.value] == len(captured)
    # ... while the genuine vehicle, restarted too, is accepted at once
    vehicle2 = MavlinkCodec(1, 1, SigningConfig(load_key_file(key_file)), signing_clock=clock)
    assert len(restarted.feed(vehicle2.encode(_pose(99)))) == 1


def test_without_the_state_file_the_same_replay_would_pass(key_file):
    """The control for the test above: it is the persisted stamp that refuses the replay."""
    clock = FakeClock()
    key = load_key_file(key_file)
    vehicle = MavlinkCodec(1, 1, SigningConfig(key, persist=False), signing_clock=clock)
    frames = [vehicle.encode(_pose(i)) for i in range(5)]
    fresh = MavlinkCodec(245, 191, SigningConfig(key, persist=False), signing_clock=clock)
    assert len(fresh.feed(b"".join(frames))) == 5


def test_periodic_save_protects_after_a_crash(key_file):
    """No close (a crash): what was accepted before the last periodic save stays refused."""
    clock = FakeClock()
    key = load_key_file(key_file)
    cfg = SigningConfig(key, persist_period_s=5.0)
    vehicle = MavlinkCodec(1, 1, SigningConfig(key, persist=False), signing_clock=clock)
    companion = MavlinkCodec(245, 191, cfg, signing_clock=clock)
    early = []
    for i in range(300):                       # 6 s at 50 Hz
        frame = vehicle.encode(_pose(i))
        early.append(frame)
        assert len(companion.feed(frame)) == 1
        clock.t += 0.02
    assert companion.session.state.saves >= 1
    state = json.loads(key_file.with_name("link.key.state").read_text())
    assert state["ends"]["245:191:0"]["incoming"]["0:1:1"] >= _stamp(early[249])
    crashed_and_restarted = MavlinkCodec(245, 191, SigningConfig(load_key_file(key_file)),
                                         signing_clock=clock)
    assert crashed_and_restarted.feed(b"".join(early[:250])) == []
    assert crashed_and_restarted.dropped["replayed"] == 250


def test_a_restarted_signer_never_reuses_a_stamp(key_file):
    """A clock that stands still (or steps back) while frames go out fast: stamps run ahead of
    it, and a restart continues after the newest one used."""
    clock = FakeClock()
    used = []
    for restart in range(3):
        signer = MavlinkCodec(1, 1, SigningConfig(load_key_file(key_file)), signing_clock=clock)
        used += [_stamp(signer.encode(_pose(i))) for i in range(500)]
        signer.close()
        clock.t -= 0.001 * restart             # even a clock stepping back a little
    assert len(set(used)) == len(used) == 1500
    assert used == sorted(used) and used[0] == signing_timestamp_now(T0)


def test_stamps_follow_the_clock_after_a_long_run(key_file):
    """A signer that ran for minutes (fake clock) stamps at the clock, not behind it, so a
    receiver that starts now accepts it at once (the stub's '+1 per frame' counter did not)."""
    clock = FakeClock()
    signer = MavlinkCodec(1, 1, SigningConfig(load_key_file(key_file)), signing_clock=clock)
    for i in range(50 * 180):                  # 3 minutes at 50 Hz
        stamp = _stamp(signer.encode(_pose(i)))
        assert stamp >= signing_timestamp_now(clock.t)
        clock.t += 0.02
    fresh = MavlinkCodec(245, 191, SigningConfig(load_key_file(key_file), persist=False),
                         signing_clock=clock)
    assert len(fresh.feed(signer.encode(_pose(0)))) == 1
    assert not fresh.dropped


def test_fresh_stream_window_is_configurable_and_old_streams_are_stale(key_file):
    clock = FakeClock()
    key = load_key_file(key_file)
    old_clock = FakeClock(T0 - 30.0)
    old = MavlinkCodec(7, 1, SigningConfig(key, persist=False), signing_clock=old_clock)
    frame = old.encode(_pose(0))               # stamped 30 s behind the receiver's clock
    default = MavlinkCodec(245, 191, SigningConfig(key, persist=False), signing_clock=clock)
    assert len(default.feed(frame)) == 1       # within the 60 s default
    strict = MavlinkCodec(245, 191, SigningConfig(key, persist=False, fresh_stream_window_s=10),
                          signing_clock=clock)
    assert strict.feed(frame) == [] and strict.dropped["stale_stream"] == 1
    assert strict.verifier.streams == {}       # a refused frame does not start the stream
    old_clock.t = T0 - 5.0                     # the same stream, now only 5 s behind
    assert len(strict.feed(old.encode(_pose(1)))) == 1
    assert strict.verifier.streams[(0, 7, 1)] >= signing_timestamp_now(T0) - 5 * STAMPS_PER_S


def test_a_damaged_state_file_is_refused_naming_it(key_file):
    from mavwire.errors import SigningKeyError

    key_file.with_name("link.key.state").write_text("{not json")
    with pytest.raises(SigningKeyError, match=r"link.key.state: signing state is not JSON"):
        MavlinkCodec(245, 191, SigningConfig(load_key_file(key_file)))
    key_file.with_name("link.key.state").write_text(json.dumps(
        {"format": "mavwire-signing-state/1", "ends": {"245:191:0": {"outgoing": -1}}}))
    with pytest.raises(SigningKeyError, match="not a 48-bit signing timestamp"):
        MavlinkCodec(245, 191, SigningConfig(load_key_file(key_file)))


def test_two_ends_share_one_state_file(key_file):
    clock = FakeClock()
    a = MavlinkCodec(1, 1, SigningConfig(load_key_file(key_file)), signing_clock=clock)
    b = MavlinkCodec(245, 191, SigningConfig(load_key_file(key_file)), signing_clock=clock)
    b.feed(a.encode(_pose(0)))
    a.feed(b.encode(_pose(0)))
    a.close()
    b.close()
    ends = json.loads(key_file.with_name("link.key.state").read_text())["ends"]
    assert set(ends) == {"1:1:0", "245:191:0"}
    assert ends["1:1:0"]["incoming"] == {"0:245:191": ends["245:191:0"]["outgoing"]}
    assert oct(os.stat(key_file.with_name("link.key.state")).st_mode & 0o777) == "0o600"
