"""MAVLink 2 signing: what we send is signed; unsigned, wrong-key and replayed frames drop."""

from __future__ import annotations

import asyncio
import time

import pytest
from pymavlink.dialects.v20 import common as mav

from companion.config import LinkConfig
from companion.mavlink_io.codec import MavlinkCodec
from companion.mavlink_io.errors import SigningKeyError
from companion.mavlink_io.signing import SigningConfig, load_key_env, load_key_file
from companion.mavlink_io.vehicle import Vehicle, signing_from_config
from .fake_px4 import FakePX4

KEY = bytes(range(32))
OTHER = bytes(range(1, 33))


def signed_sender(key: bytes, system=1, stamp=None) -> mav.MAVLink:
    m = mav.MAVLink(None, system, 1)
    m.signing.secret_key = key
    m.signing.sign_outgoing = True
    m.signing.link_id = 3
    m.signing.timestamp = stamp if stamp is not None else int(
        (time.time() - 1420070400) * 100_000)
    return m


def pack(sender: mav.MAVLink, t: int) -> bytes:
    buf = bytes(mav.MAVLink_local_position_ned_message(t, 1, 2, 3, 0, 0, 0).pack(sender))
    sender.seq = (sender.seq + 1) % 256
    return buf


def test_signed_accepted_unsigned_wrong_key_replayed_dropped():
    codec = MavlinkCodec(1, 191, SigningConfig(KEY, link_id=1))
    good = signed_sender(KEY)
    f1 = pack(good, 1)
    assert len(codec.feed(f1)) == 1
    assert len(codec.feed(pack(good, 2))) == 1
    assert codec.feed(f1) == []  # replay of an old frame
    assert codec.dropped["replayed"] == 1
    assert codec.feed(pack(mav.MAVLink(None, 1, 1), 3)) == []
    assert codec.dropped["unsigned"] == 1
    assert codec.feed(pack(signed_sender(OTHER), 4)) == []
    assert codec.dropped["bad_signature"] == 1
    # A new stream stamped more than a minute in the past is refused as stale.
    old = signed_sender(KEY, system=9, stamp=int((time.time() - 1420070400 - 120) * 100_000))
    assert codec.feed(pack(old, 5)) == []
    assert codec.dropped["stale_stream"] == 1 and codec.dropped["replayed"] == 1


def test_forged_future_timestamp_does_not_block_the_genuine_stream():
    codec = MavlinkCodec(1, 191, SigningConfig(KEY, link_id=1))
    genuine = signed_sender(KEY)
    forger = signed_sender(OTHER)
    forger.signing.link_id = genuine.signing.link_id
    forger.signing.timestamp = genuine.signing.timestamp + 10**9
    assert codec.feed(pack(forger, 1)) == []
    assert len(codec.feed(pack(genuine, 2))) == 1


def test_everything_sent_is_signed_and_verifies_with_pymavlink():
    codec = MavlinkCodec(1, 191, SigningConfig(KEY, link_id=5))
    rx = mav.MAVLink(None, 0, 0)
    rx.signing.secret_key = KEY
    for _ in range(3):
        buf = codec.encode(mav.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3))
        assert buf[2] & 0x01 and buf[-13] == 5
        msgs = rx.parse_buffer(buf)
        assert msgs and msgs[0].get_type() == "HEARTBEAT"
    assert rx.signing.goodsig_count == 3


def test_key_loading(tmp_path):
    raw = tmp_path / "raw.key"
    raw.write_bytes(KEY)
    hexf = tmp_path / "hex.key"
    hexf.write_text(KEY.hex()[:32] + "\n" + KEY.hex()[32:] + "\n")
    assert load_key_file(raw) == KEY and load_key_file(hexf) == KEY
    bad = tmp_path / "bad.key"
    bad.write_text("too short")
    with pytest.raises(SigningKeyError, match="bad.key.*32 raw bytes or 64 hex"):
        load_key_file(bad)
    with pytest.raises(SigningKeyError, match="cannot read"):
        load_key_file(tmp_path / "missing.key")
    assert load_key_env("K", {"K": KEY.hex()}) == KEY
    with pytest.raises(SigningKeyError, match="no signing key"):
        load_key_env("K", {})
    cfg = signing_from_config(LinkConfig(signing_key_file=str(raw), signing_link_id=7))
    assert cfg is not None and cfg.link_id == 7 and KEY.hex() not in repr(cfg)
    assert cfg.persisted_at == tmp_path / "raw.key.state"     # newest stamps kept beside the key
    assert signing_from_config(LinkConfig()) is None


async def test_signed_vehicle_against_signed_fake(fast_link):
    vehicle = await Vehicle.open("udpin://127.0.0.1:0", fast_link,
                                 signing=SigningConfig(KEY, link_id=2))
    fake = await FakePX4.start(vehicle.transport.local_address[1], key=KEY)
    # A spoofer on the same link without the key.
    spoof = await FakePX4.start(vehicle.transport.local_address[1], system_id=1)
    try:
        await vehicle.connect()
        await vehicle.arm()
        assert fake.armed
        pose = await vehicle.next_pose(2.0)
        assert pose is not None
        spoof.position = [50.0, 50.0, 50.0]
        spoof.stream_always = True
        await asyncio.sleep(0.3)
        assert vehicle.drop_counts()["unsigned"] > 5
        assert vehicle.pose.position_ned[0] != 50.0
        # The fake (pymavlink signing) accepted all we sent: all of it was signed.
        assert fake.mav.signing.goodsig_count > 0 and fake.mav.signing.badsig_count == 0
    finally:
        await vehicle.close()
        fake.close()
        spoof.close()
