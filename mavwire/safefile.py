"""Bounded reads of outside files: regular files only, never blocking, never unbounded.

``read_regular_file`` opens with ``O_NONBLOCK`` (a FIFO cannot stall the open), checks with
``fstat`` that the opened object is a regular file (FIFOs, devices, sockets and directories are
refused), refuses a file larger than ``max_bytes`` before reading it, and returns the bytes
with the file's identity (device, inode, size, mtime_ns) and SHA-256 digest, so that a watcher
can tell a real change of content from a touch.
"""

from __future__ import annotations

import hashlib
import os
import stat
from dataclasses import dataclass
from pathlib import Path

from mavwire.errors import InputError

__all__ = ["FileStamp", "file_identity", "read_regular_file", "short"]

_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def short(value, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters (never prints a huge expanded value)."""
    if isinstance(value, (list, tuple, dict)) and len(value) > 8:
        return f"a {type(value).__name__} of {len(value)} items"
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


@dataclass(frozen=True)
class FileStamp:
    """What a file was when it was read: identity (device, inode, size, mtime_ns) and digest."""

    device: int
    inode: int
    size: int
    mtime_ns: int
    sha256: str

    @property
    def identity(self) -> tuple[int, int, int, int]:
        return (self.device, self.inode, self.size, self.mtime_ns)


def file_identity(path) -> tuple[int, int, int, int]:
    """(device, inode, size, mtime_ns) of ``path`` (following symlinks); raises ``OSError``."""
    st = os.stat(path)
    return (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns)


def _kind(mode: int) -> str:
    for test, name in _KINDS:
        if test(mode):
            return name
    return "not a regular file"


def read_regular_file(path, max_bytes: int, what: str | None = None, error: type = InputError,
                      kind: str = "") -> tuple[bytes, FileStamp]:
    """The bytes of the regular file ``path`` (at most ``max_bytes``) and its ``FileStamp``.

    Raises ``error`` (an ``InputError``) whose message starts with ``what`` (default: the path);
    ``kind`` names the file in the message of a missing file ("no such config file")."""
    path = Path(path)
    what = what or str(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise error(f"{what}: cannot read (no such {kind + ' ' if kind else ''}file)") from None
    except OSError as exc:
        raise error(f"{what}: cannot open ({exc.strerror or exc})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise error(f"{what}: is {_kind(st.st_mode)}, not a regular file")
        if st.st_size > max_bytes:
            raise error(f"{what}: {st.st_size} bytes is more than the {max_bytes} allowed")
        chunks, total = [], 0
        while True:
            chunk = os.read(fd, min(1 << 20, max_bytes + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > max_bytes:
                raise error(f"{what}: grew past the {max_bytes} bytes allowed while being read")
    except OSError as exc:
        raise error(f"{what}: cannot read ({exc.strerror or exc})") from None
    finally:
        os.close(fd)
    data = b"".join(chunks)
    stamp = FileStamp(st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, hashlib.sha256(data).hexdigest())
    return data, stamp
