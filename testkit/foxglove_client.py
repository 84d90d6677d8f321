"""A small client of Foxglove's WebSocket protocol (``foxglove.websocket.v1``, called
``foxglove.sdk.v1`` by foxglove-sdk 0.30) for tests and benches.

Text frames are JSON ops (``serverInfo``, ``advertise``, ``unadvertise``, ...); binary frames
from the server start with an opcode byte: 1 = message data (uint32 subscription id, uint64
log time ns, payload), little-endian (the protocol's spec, foxglove/ws-protocol).
"""

from __future__ import annotations

import json
import struct
import time

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

# The protocol's first name and the name foxglove-sdk >= 0.30 answers to (same ops and frames);
# a client offers both, as the Foxglove app does, and the server picks.
SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
MESSAGE_DATA = 0x01


class FoxgloveClient:
    def __init__(self, url: str, timeout_s: float = 10.0) -> None:
        self.ws = connect(url, subprotocols=list(SUBPROTOCOLS), open_timeout=timeout_s, max_size=None).__enter__()
        self.server_info: dict | None = None
        self.channels: dict[int, dict] = {}  # channel id -> advertised channel
        self._subs: dict[int, str] = {}  # subscription id -> topic
        self.messages: dict[str, list[tuple[int, bytes]]] = {}
        self.closed = False

    @classmethod
    def when_up(cls, url: str, timeout_s: float = 30.0) -> "FoxgloveClient":
        """Connect once the server serves (retrying a refused connection up to ``timeout_s``)."""
        end = time.monotonic() + timeout_s
        while True:
            try:
                return cls(url, timeout_s=max(1.0, end - time.monotonic()))
            except OSError:
                if time.monotonic() > end:
                    raise
                time.sleep(0.1)

    @property
    def subprotocol(self) -> str | None:
        return self.ws.subprotocol

    def topics(self) -> dict[str, dict]:
        return {c["topic"]: c for c in self.channels.values()}

    def pump(self, timeout_s: float) -> None:
        """Read frames for up to ``timeout_s``."""
        end = time.monotonic() + timeout_s
        while (left := end - time.monotonic()) > 0:
            if self.closed:
                return
            try:
                frame = self.ws.recv(timeout=left)
            except TimeoutError:
                return
            except ConnectionClosed:  # the server stopped (the flight ended)
                self.closed = True
                return
            self._take(frame)

    def wait_for(self, pred, timeout_s: float) -> bool:
        end = time.monotonic() + timeout_s
        while not pred():
            if time.monotonic() > end or self.closed:
                return False
            self.pump(0.1)
        return True

    def subscribe(self, topics) -> None:
        subs = []
        for topic in topics:
            ch = self.topics()[topic]
            sid = len(self._subs) + 1
            self._subs[sid] = topic
            subs.append({"id": sid, "channelId": ch["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def _take(self, frame) -> None:
        if isinstance(frame, str):
            msg = json.loads(frame)
            op = msg.get("op")
            if op == "serverInfo":
                self.server_info = msg
            elif op == "advertise":
                for ch in msg["channels"]:
                    self.channels[ch["id"]] = ch
            elif op == "unadvertise":
                for cid in msg["channelIds"]:
                    self.channels.pop(cid, None)
            return
        if frame and frame[0] == MESSAGE_DATA:
            sid, log_time = struct.unpack_from("<IQ", frame, 1)
            topic = self._subs.get(sid)
            if topic is not None:
                self.messages.setdefault(topic, []).append((log_time, bytes(frame[13:])))

    def subscribe_all(self) -> None:
        self.subscribe(sorted(self.topics()))

    def count(self) -> int:
        return sum(len(v) for v in self.messages.values())

    def close(self) -> None:
        self.ws.close()
