"""One signing-key loader for both ends: every key-file case (issue 14)."""

from __future__ import annotations

import logging
import os
import threading

import pytest

from mavwire.errors import InputError, SigningKeyError
from mavwire.keys import SigningKey, load_key_env, load_key_file
from mavwire.signing import SigningConfig
from sitl_stub.server import StubServer

KEY = bytes(range(100, 132))


def _write(path, data: bytes, mode: int = 0o600):
    path.write_bytes(data)
    os.chmod(path, mode)
    return path


@pytest.mark.parametrize("text", [KEY.hex() + "\n", "  " + KEY.hex() + "\r\n\n",
                                  KEY.hex()[:32] + "\n" + KEY.hex()[32:] + "\n",
                                  KEY.hex().upper()])
def test_hex_with_white_space_is_read_by_both_ends(tmp_path, text):
    path = _write(tmp_path / "k", text.encode())
    key = load_key_file(path)
    assert key == KEY and isinstance(key, SigningKey)
    # the stub takes the same file (it refused a trailing newline before)
    stub = StubServer(signing_key=str(path), bind_port=0)
    assert stub.inbound.verifier is not None


def test_raw_32_bytes(tmp_path):
    raw = bytes([0x0A] * 8) + bytes(range(24))       # newlines and zeros inside: still raw
    assert load_key_file(_write(tmp_path / "raw", raw)) == raw


@pytest.mark.parametrize("size", [0, 31, 33, 63, 65, 5000])
def test_wrong_sizes_are_refused_naming_the_file(tmp_path, size):
    path = _write(tmp_path / f"key{size}", b"k" * size)
    with pytest.raises(SigningKeyError, match=f"key{size}.*32 raw bytes or 64 hex digits"):
        load_key_file(path)


def test_64_characters_that_are_not_hex(tmp_path):
    with pytest.raises(SigningKeyError, match="not hex digits"):
        load_key_file(_write(tmp_path / "k", b"z" * 64))


def test_fifo_is_refused_at_once_without_blocking(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    box = {}

    def load():
        try:
            load_key_file(fifo)
        except SigningKeyError as exc:
            box["error"] = str(exc)

    t = threading.Thread(target=load, daemon=True)
    t.start()
    t.join(2.0)
    assert not t.is_alive(), "loading a FIFO blocked"
    assert "is a FIFO, not a regular file" in box["error"] and "fifo" in box["error"]


def test_directory_and_missing_file(tmp_path):
    with pytest.raises(SigningKeyError, match="is a directory, not a regular file"):
        load_key_file(tmp_path)
    with pytest.raises(SigningKeyError, match="missing.*cannot read"):
        load_key_file(tmp_path / "missing")
    assert issubclass(SigningKeyError, InputError)   # exit status 2 at the command line


def test_group_or_world_readable_key_warns(tmp_path, caplog):
    private = _write(tmp_path / "private", KEY.hex().encode(), 0o600)
    shared = _write(tmp_path / "shared", KEY.hex().encode(), 0o644)
    group = _write(tmp_path / "group", KEY.hex().encode(), 0o640)
    with caplog.at_level(logging.WARNING, logger="mavwire.keys"):
        assert load_key_file(private) == KEY
        assert caplog.records == []
        assert load_key_file(shared) == KEY
        assert load_key_file(group) == KEY
    msgs = [r.getMessage() for r in caplog.records]
    assert len(msgs) == 2
    assert "shared" in msgs[0] and "readable by others" in msgs[0] and "644" in msgs[0]
    assert "group" in msgs[1] and "readable by its group" in msgs[1]


def test_key_never_printed_and_state_beside_the_file(tmp_path):
    path = _write(tmp_path / "k.key", KEY)
    key = load_key_file(path)
    assert KEY.hex() not in repr(key) and KEY.hex() not in str(key)
    assert key.state_path == tmp_path / "k.key.state"
    cfg = SigningConfig(key)
    assert cfg.persisted_at == tmp_path / "k.key.state" and KEY.hex() not in repr(cfg)
    assert SigningConfig(key, persist=False).persisted_at is None
    env = load_key_env("K", {"K": " " + KEY.hex() + "\n"})
    assert env == KEY and env.state_path is None and SigningConfig(env).persisted_at is None
