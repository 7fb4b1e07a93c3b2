"""A minimal Foxglove WebSocket client (protocol ``foxglove.sdk.v1``) for the tests and
``scripts/bench_ros.py --foxglove``: it takes the server's advertisements, subscribes to
every channel (or the topics asked for) and keeps each message: topic, log time, bytes.

``slow=True`` makes it a client that never reads (its receive buffer shrunk): the server
must drop for it, never stall the run.  As a script it is the benchmark's viewer:

    python tests/support/foxglove_client.py ws://127.0.0.1:8765 --until-closed
"""

from __future__ import annotations

import argparse
import json
import socket
import struct
import sys
import threading
import time

import websocket

SUBPROTOCOL = "foxglove.sdk.v1"


class FoxgloveClient:
    def __init__(self, url: str, topics: list[str] | None = None, *, slow: bool = False,
                 keep: bool = True, connect_timeout: float = 20.0):
        self.url, self.wanted, self.keep = url, topics, keep
        self.channels: dict[int, dict] = {}  # channel id -> advertised channel
        self.subs: dict[int, dict] = {}  # subscription id -> channel
        self.messages: list[tuple[str, int, bytes]] = []
        self.counts: dict[str, int] = {}
        self.server_info: dict | None = None
        self.playback_states: list[tuple[int, int, float]] = []  # (status: 0 playing 1 paused, time, speed)
        self.closed = threading.Event()
        self.error: BaseException | None = None
        opts = [(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)] if slow else []
        end = time.monotonic() + connect_timeout
        while True:
            try:
                self.ws = websocket.create_connection(url, subprotocols=[SUBPROTOCOL],
                                                      sockopt=opts, timeout=10)
                break
            except OSError:
                if time.monotonic() > end:
                    raise
                time.sleep(0.1)
        self.subprotocol = self.ws.getsubprotocol()
        self._lock = threading.Lock()
        self._thread = None
        if slow:
            self._read_control_only()
        else:
            self._thread = threading.Thread(target=self._loop, daemon=True)
            self._thread.start()

    # a slow client reads the first advertisements, subscribes, then never reads again
    def _read_control_only(self) -> None:
        end = time.monotonic() + 5
        while not self.channels and time.monotonic() < end:
            self._handle(self.ws.recv())

    def _loop(self) -> None:
        self.ws.settimeout(None)
        try:
            while True:
                frame = self.ws.recv()
                if frame in ("", b""):  # the server closed the connection
                    break
                self._handle(frame)
        except (websocket.WebSocketConnectionClosedException, OSError):
            pass
        except BaseException as e:  # noqa: BLE001 - reported by the test
            self.error = e
        finally:
            self.closed.set()

    def _handle(self, frame) -> None:
        if isinstance(frame, str):
            msg = json.loads(frame)
            if msg.get("op") == "serverInfo":
                self.server_info = msg
            elif msg.get("op") == "advertise":
                new = []
                for ch in msg["channels"]:
                    self.channels[ch["id"]] = ch
                    if self.wanted is None or ch["topic"] in self.wanted:
                        sid = len(self.subs) + 1
                        self.subs[sid] = ch
                        new.append({"id": sid, "channelId": ch["id"]})
                if new:
                    self.ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
            return
        if frame and frame[0] == 5 and len(frame) >= 14:  # playback state: status, time, speed
            status, now, speed = struct.unpack_from("<BQf", frame, 1)
            with self._lock:
                self.playback_states.append((status, now, speed))
            return
        if not frame or frame[0] != 1:  # 1 = message data
            return
        sid, log_time = struct.unpack_from("<IQ", frame, 1)
        topic = self.subs[sid]["topic"]
        with self._lock:
            self.counts[topic] = self.counts.get(topic, 0) + 1
            if self.keep:
                self.messages.append((topic, log_time, bytes(frame[13:])))

    def topic(self, name: str) -> list[tuple[int, bytes]]:
        with self._lock:
            return [(t, d) for topic, t, d in self.messages if topic == name]

    def playback(self, paused: bool, speed: float = 1.0, request_id: str = "test") -> None:
        """The protocol's playback control request (opcode 3): pause or play, at ``speed``."""
        rid = request_id.encode()
        self.ws.send_binary(struct.pack("<BBfBQI", 3, 1 if paused else 0, speed, 0, 0, len(rid)) + rid)

    def schema(self, topic: str) -> dict:
        return next(ch for ch in self.channels.values() if ch["topic"] == topic)

    def wait_closed(self, timeout: float) -> bool:
        return self.closed.wait(timeout)

    def close(self) -> None:
        try:
            self.ws.close(timeout=1)
        except (OSError, websocket.WebSocketException):
            pass
        if self._thread is not None:
            self._thread.join(5)

    def abort(self) -> None:
        """Vanish: drop the TCP connection without a closing handshake."""
        sock = self.ws.sock  # once: the client's reader thread drops it when it sees the end
        if sock is None:
            return
        try:
            sock.shutdown(socket.SHUT_RDWR)
            sock.close()
        except OSError:
            pass


def main() -> int:
    ap = argparse.ArgumentParser(description="a Foxglove viewer that takes every message")
    ap.add_argument("url")
    ap.add_argument("--topics", default=None,
                    help="comma-separated topics to subscribe to (default: every channel)")
    ap.add_argument("--until-closed", action="store_true",
                    help="stay connected until the server closes (default: 5 s)")
    args = ap.parse_args()
    c = FoxgloveClient(args.url, args.topics.split(",") if args.topics else None, keep=False)
    c.wait_closed(None if args.until_closed else 5.0)
    c.close()
    print(json.dumps({"messages": sum(c.counts.values()), "topics": len(c.counts)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
