"""A small client of the Foxglove WebSocket protocol (subprotocols
``foxglove.sdk.v1``, which foxglove-sdk 0.30 speaks and requires, and the
older name ``foxglove.websocket.v1``, same frames), written for the tests from the protocol's
specification: the server's JSON text frames (``serverInfo``, ``advertise``,
...) and binary frames whose first byte is the opcode; ``messageData`` (0x01)
is ``u32 subscription id, u64 log time [ns], payload``, little-endian. The
client sends ``subscribe`` with its own subscription ids. No code of the
SDK's is used: it checks the server from outside, as Foxglove would."""

from __future__ import annotations

import json
import struct
import time

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
OP_MESSAGE_DATA = 0x01


class FoxgloveClient:
    def __init__(self, url: str, timeout_s: float = 30.0):
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                self.ws = connect(url, subprotocols=list(SUBPROTOCOLS), open_timeout=5, max_size=None,
                                  legacy=True)  # websockets 17: a connection used outside a with block
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.1)
        assert self.ws.subprotocol in SUBPROTOCOLS
        self.server_info: dict | None = None
        self.channels: dict[int, dict] = {}  # channel id -> advertisement
        self.subs: dict[int, int] = {}  # subscription id -> channel id
        self.messages: list[tuple[str, int, bytes]] = []  # (topic, log time ns, payload)
        self.closed = False

    def _handle(self, frame) -> None:
        if isinstance(frame, str):
            msg = json.loads(frame)
            op = msg.get("op")
            if op == "serverInfo":
                self.server_info = msg
            elif op == "advertise":
                for ch in msg["channels"]:
                    self.channels[int(ch["id"])] = ch
            elif op == "unadvertise":
                for cid in msg["channelIds"]:
                    self.channels.pop(int(cid), None)
            return
        if frame and frame[0] == OP_MESSAGE_DATA:
            sub, t_ns = struct.unpack_from("<IQ", frame, 1)
            topic = self.channels[self.subs[sub]]["topic"]
            self.messages.append((topic, t_ns, bytes(frame[13:])))

    def pump(self, seconds: float) -> None:
        """Receive for ``seconds`` (or until the server closes the connection)."""
        end = time.monotonic() + seconds
        while not self.closed and time.monotonic() < end:
            try:
                frame = self.ws.recv(timeout=max(0.01, min(0.2, end - time.monotonic())))
            except TimeoutError:
                continue
            except ConnectionClosed:
                self.closed = True
                return
            self._handle(frame)

    def wait_for_topics(self, topics, timeout_s: float = 30.0) -> None:
        end = time.monotonic() + timeout_s
        while set(topics) - {c["topic"] for c in self.channels.values()}:
            if time.monotonic() > end or self.closed:
                raise AssertionError(f"not advertised: {set(topics) - {c['topic'] for c in self.channels.values()}}")
            self.pump(0.1)

    def subscribe(self, topics) -> None:
        subs = []
        for cid, ch in self.channels.items():
            if ch["topic"] in topics:
                sid = len(self.subs) + 1
                self.subs[sid] = cid
                subs.append({"id": sid, "channelId": cid})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def by_topic(self, topic: str) -> list[tuple[int, dict]]:
        return [(t, json.loads(p)) for tp, t, p in self.messages if tp == topic]

    def close(self) -> None:
        try:
            self.ws.close()
        except Exception:  # noqa: BLE001
            pass
