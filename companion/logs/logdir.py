"""Checking a ``--log-dir`` before the link opens: each problem named for what it is."""

from __future__ import annotations

import errno
import os
import shutil
import tempfile
from pathlib import Path

from companion.errors import InputError

__all__ = ["check_log_dir", "DEFAULT_MIN_FREE_BYTES"]

DEFAULT_MIN_FREE_BYTES = 64 * 1024 * 1024  # a 30-minute flight writes ~25 MB of ticks and ~20 MB of tlog


def _mb(n: float) -> str:
    return f"{n / 1e6:.1f} MB"


def check_log_dir(path: str | Path, min_free_bytes: int = DEFAULT_MIN_FREE_BYTES) -> Path:
    """Create ``path`` if needed and make sure a flight log can be written there.

    Raises ``InputError`` with one line: under a file, a symlink loop, not a folder, not
    writable, or less than ``min_free_bytes`` free. Returns the folder.
    """
    p = Path(path)
    label = f"--log-dir {p}"
    # Walk down from the root: the first component that is not a folder names the problem.
    parts = p.absolute().parts
    for i in range(1, len(parts) + 1):
        sub = Path(*parts[:i])
        try:
            sub.stat()
        except FileNotFoundError:
            if sub.is_symlink():
                raise InputError(f"{label}: {sub} is a dangling symbolic link") from None
            break
        except OSError as exc:
            if exc.errno == errno.ELOOP:
                raise InputError(f"{label}: symbolic link loop at {sub}") from None
            if exc.errno == errno.ENOTDIR:
                raise InputError(f"{label}: under a file ({Path(*parts[: i - 1])} is not a folder)") from None
            raise InputError(f"{label}: cannot inspect {sub} ({exc.strerror or exc})") from None
        if not os.path.isdir(sub):
            where = "is a file, not a folder" if i == len(parts) else f"is under a file ({sub} is not a folder)"
            raise InputError(f"{label}: {where}")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{label}: cannot create the folder ({exc.strerror or exc})") from None
    try:
        fd, probe = tempfile.mkstemp(prefix=".write-probe-", dir=p)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(f"{label}: not writable ({exc.strerror or exc})") from None
    free = shutil.disk_usage(p).free
    if free < min_free_bytes:
        raise InputError(f"{label}: too little free space ({_mb(free)} free, {_mb(min_free_bytes)} needed)")
    return p
