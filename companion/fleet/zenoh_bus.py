"""``ZenohBus``: the fleet's transport over Zenoh (``eclipse-zenoh``), peer mode by default.

Each member publishes on ``<key_prefix>/<vehicle_id>`` and subscribes to ``<key_prefix>/*``
(its own messages are dropped by key). Zenoh calls the subscriber from its own threads; the
messages wait in a thread-safe deque for ``receive()``. Endpoints and mode come from
``FleetConfig``; in tests several sessions run in one process, connected over loopback TCP.
"""

from __future__ import annotations

import collections
import json

from companion.errors import InputError
from companion.fleet.settings import FleetConfig

__all__ = ["ZenohBus", "zenoh_config", "FleetTransportError"]

_MAX_INBOX = 10_000  # a member that stops reading must not grow memory without bound


class FleetTransportError(InputError):
    """The fleet's transport cannot start with the configured endpoints (exit 2, one line)."""


def zenoh_config(cfg: FleetConfig):
    """The ``zenoh.Config`` of ``cfg`` (mode, listen and connect endpoints, scouting)."""
    import zenoh

    c = zenoh.Config()
    c.insert_json5("mode", json.dumps(cfg.mode))
    if cfg.listen:
        c.insert_json5("listen/endpoints", json.dumps(list(cfg.listen)))
    if cfg.connect:
        c.insert_json5("connect/endpoints", json.dumps(list(cfg.connect)))
    c.insert_json5("scouting/multicast/enabled", json.dumps(bool(cfg.multicast_scouting)))
    return c


class ZenohBus:
    """A ``FleetBus`` over one Zenoh session (module docstring); ``sent_bytes`` counts payload."""

    def __init__(self, cfg: FleetConfig) -> None:
        import zenoh

        if cfg.vehicle_id < 1:
            raise ValueError("fleet.vehicle_id: a fleet member needs an id >= 1")
        self._own = f"{cfg.key_prefix}/{cfg.vehicle_id}"
        self._inbox: collections.deque = collections.deque(maxlen=_MAX_INBOX)
        try:
            self.session = zenoh.open(zenoh_config(cfg))
        except Exception as exc:  # noqa: BLE001 - zenoh raises its own ZError
            raise FleetTransportError(f"fleet: cannot open the Zenoh session ({cfg.mode}, listen "
                                      f"{list(cfg.listen)}, connect {list(cfg.connect)}): {exc}") from None
        self._pub = self.session.declare_publisher(self._own)
        self._sub = self.session.declare_subscriber(f"{cfg.key_prefix}/*", self._on_sample)
        self.sent = 0
        self.sent_bytes = 0
        self._closed = False

    def _on_sample(self, sample) -> None:
        if str(sample.key_expr) == self._own:
            return
        self._inbox.append(sample.payload.to_bytes())

    def publish(self, data: bytes) -> None:
        if self._closed:
            return
        self._pub.put(bytes(data))
        self.sent += 1
        self.sent_bytes += len(data)

    def receive(self) -> list[bytes]:
        out = []
        while self._inbox:
            out.append(self._inbox.popleft())
        return out

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for obj in (self._sub, self._pub):
            try:
                obj.undeclare()
            except Exception:  # noqa: BLE001 - the session may already be gone
                pass
        self.session.close()
