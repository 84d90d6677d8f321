"""SPEC §9: the newest signing timestamps, kept across restarts in a state file beside the key.

One JSON file (``<key file>.state`` by default) may serve several link ends that share the key
(the companion and the stub on one machine): each end has its own section, named by its own
``system:component:link`` ids::

    {"format": "mavwire-signing-state/1",
     "ends": {"245:191:0": {"outgoing": 123456789, "incoming": {"0:1:1": 123456700}}}}

``outgoing`` is the newest stamp the end sent, ``incoming`` the newest accepted per stream
``link:system:component``. Saving rewrites only our section: under an exclusive ``flock`` of
``<state>.lock`` it reads the file, replaces the section, writes a temporary file (mode 0600),
fsyncs it and renames it over the old one, so a crash never leaves a half-written file.
A state file that is not a regular file or not this format is refused (``SigningKeyError``
naming the file): delete it to start afresh, accepting that frames captured before are not
known to be old.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: two ends saving at once may lose a section
    fcntl = None

from mavwire.errors import SigningKeyError
from mavwire.signing import Stream

__all__ = ["SigningState", "STATE_FORMAT"]

STATE_FORMAT = "mavwire-signing-state/1"
_MAX_STATE_BYTES = 1 << 20
_MAX_STAMP = (1 << 48) - 1


def _stamp(value: object, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= _MAX_STAMP:
        raise SigningKeyError(f"{where}: not a 48-bit signing timestamp: {value!r}")
    return value


def _stream(name: str, where: str) -> Stream:
    parts = name.split(":")
    try:
        ids = tuple(int(p) for p in parts)
    except ValueError:
        ids = ()
    if len(ids) != 3 or not all(0 <= i <= 255 for i in ids):
        raise SigningKeyError(f"{where}: stream {name!r} is not LINK:SYSTEM:COMPONENT")
    return ids  # type: ignore[return-value]


class SigningState:
    """The state-file section of one link end (our ``system``, ``component``, ``link_id``)."""

    def __init__(self, path: str | os.PathLike, system: int, component: int,
                 link_id: int) -> None:
        self.path = Path(path)
        self.end = f"{system}:{component}:{link_id}"
        self.saves = 0

    # ------------------------------------------------------------------ reading
    def _read_all(self) -> dict:
        try:
            st = os.stat(self.path)
        except FileNotFoundError:
            return {"format": STATE_FORMAT, "ends": {}}
        except OSError as exc:
            raise SigningKeyError(f"{self.path}: cannot read signing state "
                                  f"({exc.strerror or exc})") from exc
        if not stat.S_ISREG(st.st_mode):
            raise SigningKeyError(f"{self.path}: signing state is not a regular file")
        if st.st_size > _MAX_STATE_BYTES:
            raise SigningKeyError(f"{self.path}: signing state of {st.st_size} bytes is too large")
        try:
            fd = os.open(self.path, os.O_RDONLY | os.O_NONBLOCK)
            try:
                raw = os.read(fd, _MAX_STATE_BYTES + 1)
            finally:
                os.close(fd)
            data = json.loads(raw.decode("utf-8"))
        except OSError as exc:
            raise SigningKeyError(f"{self.path}: cannot read signing state "
                                  f"({exc.strerror or exc})") from exc
        except (UnicodeDecodeError, ValueError) as exc:
            raise SigningKeyError(f"{self.path}: signing state is not JSON ({exc}); delete it "
                                  "to start afresh") from None
        if (not isinstance(data, dict) or data.get("format") != STATE_FORMAT
                or not isinstance(data.get("ends"), dict)):
            raise SigningKeyError(f"{self.path}: not a {STATE_FORMAT} file")
        return data

    def load(self) -> tuple[int, dict[Stream, int]]:
        """(newest outgoing stamp, newest incoming stamp per stream) of our end; 0, {} if none."""
        section = self._read_all()["ends"].get(self.end)
        if section is None:
            return 0, {}
        where = f"{self.path}: end {self.end}"
        if not isinstance(section, dict) or not isinstance(section.get("incoming", {}), dict):
            raise SigningKeyError(f"{where}: expected outgoing and incoming stamps")
        outgoing = _stamp(section.get("outgoing", 0), f"{where} outgoing")
        incoming = {_stream(k, where): _stamp(v, f"{where} stream {k}")
                    for k, v in section.get("incoming", {}).items()}
        return outgoing, incoming

    # ------------------------------------------------------------------ writing
    def save(self, outgoing: int, incoming: dict[Stream, int], sync: bool = True) -> None:
        """Replace our section atomically (see the module docstring); ``OSError`` if it fails."""
        section = {"outgoing": int(outgoing),
                   "incoming": {f"{a}:{b}:{c}": int(v) for (a, b, c), v in incoming.items()}}
        lock = os.open(f"{self.path}.lock", os.O_RDWR | os.O_CREAT, 0o600)
        try:
            if fcntl is not None:
                fcntl.flock(lock, fcntl.LOCK_EX)
            try:
                data = self._read_all()
            except SigningKeyError:
                data = {"format": STATE_FORMAT, "ends": {}}   # we were told to go on from it
            data["ends"][self.end] = section
            tmp = self.path.with_name(f"{self.path.name}.tmp{os.getpid()}")
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
            try:
                os.write(fd, json.dumps(data, sort_keys=True).encode("ascii"))
                if sync:
                    os.fsync(fd)
            finally:
                os.close(fd)
            os.replace(tmp, self.path)
            self.saves += 1
        finally:
            os.close(lock)
