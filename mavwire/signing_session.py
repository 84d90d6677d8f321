"""One link end's signing: verifier, outgoing stamps and their state file, saved on a period.

``SigningSession(config, system, component)`` restores the newest stamps from
``config.persisted_at`` (if any), verifies incoming frames (``check``), stamps outgoing ones
(``next_stamp``) and saves the state every ``config.persist_period_s`` of its clock (checked
on each frame, so a quiet link saves at ``close``) and on ``close``. A save that fails (disk
full, folder gone) is counted in ``save_errors`` and retried on the next period; signing goes on.
"""

from __future__ import annotations

import logging
import time

from mavwire.signing import (Clock, OutgoingStamps, Refusal, SignatureVerifier, SigningConfig,
                             signing_timestamp_now)
from mavwire.signing_state import SigningState

__all__ = ["SigningSession"]

log = logging.getLogger(__name__)


class SigningSession:
    """Verifier + outgoing stamps + state file of one link end (see the module docstring)."""

    def __init__(self, config: SigningConfig, system: int, component: int,
                 clock: Clock = time.time) -> None:
        self.config = config
        self._clock = clock
        path = config.persisted_at
        self.state = SigningState(path, system, component, config.link_id) if path else None
        outgoing, incoming = self.state.load() if self.state is not None else (0, {})
        self.verifier = SignatureVerifier(config, incoming, clock)
        self.stamps = OutgoingStamps(outgoing, clock)
        self.save_errors = 0
        self._period = config.persist_period_s
        self._next_save = clock() + self._period
        self.closed = False

    def check(self, frame: bytes | bytearray, msg_id: int) -> Refusal | None:
        """``SignatureVerifier.check``, then the periodic save if it is due."""
        refusal = self.verifier.check(frame, msg_id)
        if self.state is not None and self._clock() >= self._next_save:
            self.save(sync=False)
        return refusal

    def next_stamp(self) -> int:
        """The stamp for the next outgoing frame (``OutgoingStamps.next``), saving if due."""
        stamp = self.stamps.next()
        if self.state is not None and self._clock() >= self._next_save:
            self.save(sync=False)
        return stamp

    @property
    def clock_stamp(self) -> int:
        """Our clock as a signing timestamp."""
        return signing_timestamp_now(self._clock())

    def save(self, sync: bool = True) -> bool:
        """Write the newest stamps now; False (counted, logged once) if the disk refused."""
        self._next_save = self._clock() + self._period
        if self.state is None:
            return False
        try:
            self.state.save(self.stamps.last, self.verifier.streams, sync=sync)
        except OSError as exc:
            if not self.save_errors:
                log.warning("%s: cannot save signing state (%s)", self.state.path,
                            exc.strerror or exc)
            self.save_errors += 1
            return False
        return True

    def close(self) -> None:
        """Save the state (fsynced) once; later calls do nothing."""
        if not self.closed:
            self.closed = True
            self.save(sync=True)
