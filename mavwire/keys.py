"""The one MAVLink 2 signing-key loader (companion and stub alike).

A key is 32 bytes: a file of exactly 32 raw bytes, or 64 hex digits with any surrounding (or
separating) white space, e.g. ``openssl rand -hex 32 > key``; or an environment variable of 64
hex digits. Never from the command line, and the key never appears in a message or a repr.

A key file must be a regular file: a FIFO, a directory, a device or a socket is refused from
``stat`` alone, before any ``open`` (a FIFO opened for reading would block until a writer came);
the file is then opened non-blocking and checked again on the open descriptor, so a swap between
the two is refused too. A file of a size no key can have is refused without reading it. A key
file readable by its group or by others is used, with a warning on the ``mavwire.keys`` logger
(on stderr when logging is not configured).

A key loaded from a file knows where its signing state lives (``SigningKey.state_path``,
``<key file>.state``: see ``signing_state``).
"""

from __future__ import annotations

import logging
import os
import stat
from pathlib import Path

from mavwire.errors import SigningKeyError

__all__ = ["SigningKey", "load_key_file", "load_key_env", "parse_key", "KEY_BYTES",
           "MAX_KEY_FILE_BYTES"]

log = logging.getLogger(__name__)

KEY_BYTES = 32
#: 64 hex digits with generous white space; anything larger cannot be a key.
MAX_KEY_FILE_BYTES = 4096


class SigningKey(bytes):
    """32 key bytes that remember where they came from; the repr never shows the key.

    ``source``: the file or variable named in messages. ``state_path``: ``<file>.state`` for a
    key file (where the newest signing timestamps are kept), ``None`` for other sources.
    """

    source: str
    state_path: Path | None

    def __new__(cls, data: bytes, source: str, state_path: Path | None = None) -> "SigningKey":
        obj = super().__new__(cls, data)
        obj.source = source
        obj.state_path = state_path
        return obj

    def __repr__(self) -> str:
        return f"SigningKey(<{len(self)} bytes from {self.source}>)"

    __str__ = __repr__


def parse_key(data: bytes, where: str) -> bytes:
    """The 32 key bytes in ``data`` (raw, or 64 hex digits with white space around or inside)."""
    if len(data) == KEY_BYTES:
        return bytes(data)
    compact = b"".join(data.split())
    if len(compact) == 2 * KEY_BYTES:
        try:
            return bytes.fromhex(compact.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            raise SigningKeyError(f"{where}: signing key of 64 characters is not hex digits") \
                from None
    raise SigningKeyError(
        f"{where}: signing key must be 32 raw bytes or 64 hex digits "
        f"(got {len(data)} bytes, {len(compact)} without white space)")


def _kind(mode: int) -> str | None:
    """What a non-regular file is, or None for a regular file."""
    if stat.S_ISREG(mode):
        return None
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISSOCK, "a socket"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device")):
        if test(mode):
            return name
    return "not a regular file"


def _check_file(path: Path, st: os.stat_result) -> None:
    kind = _kind(st.st_mode)
    if kind is not None:
        raise SigningKeyError(f"{path}: signing key file is {kind}, not a regular file")
    if not (st.st_size == KEY_BYTES or 2 * KEY_BYTES <= st.st_size <= MAX_KEY_FILE_BYTES):
        raise SigningKeyError(
            f"{path}: signing key must be 32 raw bytes or 64 hex digits "
            f"(file has {st.st_size} bytes)")


def load_key_file(path: str | os.PathLike) -> SigningKey:
    """Read a 32-byte signing key from ``path``; ``SigningKeyError`` naming the file if not."""
    path = Path(path)
    try:
        _check_file(path, os.stat(path))
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise SigningKeyError(f"{path}: cannot read signing key ({exc.strerror or exc})") \
            from exc
    try:
        st = os.fstat(fd)
        _check_file(path, st)
        data = os.read(fd, MAX_KEY_FILE_BYTES + 1)
    except OSError as exc:
        raise SigningKeyError(f"{path}: cannot read signing key ({exc.strerror or exc})") \
            from exc
    finally:
        os.close(fd)
    key = parse_key(data, str(path))
    if st.st_mode & (stat.S_IRGRP | stat.S_IROTH):
        log.warning("%s: signing key file is readable by %s (mode %03o); chmod 600 it",
                    path, "others" if st.st_mode & stat.S_IROTH else "its group",
                    st.st_mode & 0o777)
    return SigningKey(key, str(path), Path(str(path) + ".state"))


def load_key_env(name: str, environ: dict | None = None) -> SigningKey:
    """Read a 64-hex-digit signing key from the environment variable ``name``."""
    env = os.environ if environ is None else environ
    value = env.get(name)
    where = f"environment variable {name}"
    if value is None or not value.strip():
        raise SigningKeyError(f"{where}: no signing key set")
    return SigningKey(parse_key(value.encode("utf-8", errors="replace"), where), where)
