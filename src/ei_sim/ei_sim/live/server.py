"""The run over the Foxglove WebSocket protocol (``--foxglove [HOST:]PORT``), with the
official ``foxglove-sdk`` server.

Every topic of the run is a channel with the bag's name, the bag's ``ros2msg`` schema
(:func:`ei_msgs_py.codecs.msgdefs.message_definition`, the text :class:`BagWriter` writes)
and ``cdr`` encoding, and carries the very bytes the bag gets, logged at the bag's log
time (sim time, :func:`ei_msgs_py.topics.log_time_function`).  Foxglove decodes them as it
decodes the bag.  One more channel, ``/ei/progress`` (JSON), carries the trial's progress
for the shipped layout (``docs/foxglove/layout.json``): tick, sim time, pucks delivered,
how many robots are using each method.

Where the bytes come from: :meth:`LiveServer.tap_node` wraps the publishers and the raw
subscriptions of the simulator node (nothing in the node changes): what it publishes
(observations, ``/clock``, poses, markers, the end-of-trial topics) and what it receives
(every robot's commands and telemetry) is logged before it goes on.  The simulator's
process already holds every byte of the run, so a viewer costs no extra DDS delivery.

A slow or vanished client never stalls the run: :meth:`foxglove.Channel.log` never
blocks; the SDK keeps a bounded outbox per client (``message_backlog_size``, 1024
messages) and drops the oldest message for that client when it is full (a client whose
control queue fills too is disconnected).  The SDK does not count the dropped messages;
it logs once when a client's outbox first overflows, and that is what is counted here
(:attr:`LiveServer.overflowed`, per client).  The built-in view counts the ticks it
missed on its side.  Nothing of this touches the trial: the tap only reads the bytes.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Callable, Iterable

from ei_coordination.config import ConfigError
from ei_msgs_py import codecs, topics
from ei_msgs_py.records import Method

from ei_sim.live.address import url_host

__all__ = ["PROGRESS_TOPIC", "RUN_TOPIC", "LATCHED", "LiveServer", "METHOD_NAMES"]

PROGRESS_TOPIC = "/ei/progress"
RUN_TOPIC = "/ei/run"  # the run's selector, seed, robots, cost, world (JSON), for a joining viewer
# the state topics whose latest message a viewer gets as soon as it subscribes (a page
# joining mid-run draws the arena, the home and every robot at once)
LATCHED = (topics.MARKERS, topics.ROBOT_POSES, topics.PUCK_POSES, PROGRESS_TOPIC, RUN_TOPIC)
METHOD_NAMES = {-1: "foraging", **{int(m): m.label for m in Method}}  # the registered methods
_PROGRESS_SCHEMA = {
    "type": "object",
    "title": "ei/Progress",
    "properties": {
        "tick": {"type": "integer"}, "ticks": {"type": "integer"},
        "sim_time_s": {"type": "number"}, "delivered": {"type": "integer"},
        "pucks": {"type": "integer"}, "robots": {"type": "integer"},
        "done": {"type": "boolean"},
        "methods": {"type": "object", "properties": {
            name: {"type": "integer"} for name in METHOD_NAMES.values()}},
        "shares": {"type": "array", "items": {"type": "object", "properties": {
            "method": {"type": "string"}, "robots": {"type": "integer"},
            "share": {"type": "number"}}}},
    },
}
_ALWAYS = (topics.PUCK_POSES, topics.SUMMARY, topics.MARKERS, topics.ROBOT_POSES)  # looked at, watched or not
_SDK_LOGGER = "foxglove.websocket"
LINGER_S = 0.5  # at the end, how long clients get to take what is queued for them
STOP_WAIT_S = 1.0  # then how long the server's stop may wait for them
WATCH_S = 0.2  # how often the server's connections are counted


class _Listener:
    """The SDK's ServerListener: which clients subscribe to something."""

    def __init__(self, owner: "LiveServer"):
        self.owner = owner

    def on_subscribe(self, client, channel) -> None:
        with self.owner._lock:
            self.owner.clients.add(client.id)
            self.owner.subscriptions += 1
        self.owner._joined(channel.topic)

    def on_playback_control_request(self, request):
        return self.owner._playback_request(request)

    def on_unsubscribe(self, client, channel) -> None:
        with self.owner._lock:
            self.owner.subscriptions = max(0, self.owner.subscriptions - 1)


class _OverflowCounter(logging.Handler):
    """Counts the SDK's "outbox for client X full" records, per client."""

    def __init__(self, owner: "LiveServer"):
        super().__init__(logging.INFO)
        self.owner = owner

    def emit(self, record: logging.LogRecord) -> None:
        try:
            text = record.getMessage()
        except Exception:  # noqa: BLE001 - a log record must never break the run
            return
        if "full" in text and "client" in text:
            who = text.split("client", 1)[1].split()[0] if "client " in text else "?"
            with self.owner._lock:
                self.owner.overflowed[who] = self.owner.overflowed.get(who, 0) + 1


class _ConnectionWatch:
    """The clients connected to the server, as the kernel sees them: the server side of
    every established TCP connection on its port, polled from ``/proc/net/tcp*`` every
    :data:`WATCH_S` (the SDK reports subscriptions, not connections, so a client that
    connects and subscribes to nothing, or to what another already has, was not counted:
    "1 client(s)" with more than 200 connected).  Each remote address and port is one
    client; a connection shorter than a poll may be missed."""

    def __init__(self, port: int):
        self.port = port
        self.peers: set[str] = set()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="live-clients", daemon=True)
        self._thread.start()

    def poll(self) -> None:
        from ei_ros.dds import local_port, socket_rows

        try:
            rows = socket_rows("tcp")
        except Exception:  # noqa: BLE001 - counting must never break the run
            return
        self.peers.update(f[2] for f in rows
                          if len(f) > 3 and f[3] == "01" and local_port(f) == self.port)

    def _run(self) -> None:
        while not self._stop.wait(WATCH_S):
            self.poll()

    def stop(self) -> None:
        self.poll()
        self._stop.set()
        self._thread.join(2 * WATCH_S + 1.0)


class LiveServer:
    """A Foxglove WebSocket server for one run's topics (``specs``: :class:`TopicSpec`).

    ``period_ns`` is the trial's dt (log times of tick-stamped messages); ``ticks`` the
    trial length (for the progress channel).  Raises ConfigError when it cannot listen
    (a port in use, an address not of this machine).  Use as a context manager or call
    :meth:`close`.
    """

    def __init__(self, host: str, port: int, specs: Iterable[topics.TopicSpec], period_ns: int, *,
                 ticks: int = 0, marker_every: int = 5, backlog: int | None = None,
                 flag: str = "--foxglove", name: str = "ei-forage", run_info: dict | None = None,
                 playback=None, time_range: tuple[int, int] | None = None):
        import foxglove
        from foxglove import Channel, Schema

        from ei_msgs_py.codecs.msgdefs import message_definition

        self._lock = threading.Lock()
        self.clients: set[int] = set()  # ids of the clients that subscribed to something
        self.subscriptions = 0
        self.overflowed: dict[str, int] = {}  # client address -> outbox overflows logged
        self.logged = 0  # messages handed to the SDK (some client was subscribed)
        self.period_ns = max(1, int(period_ns))
        self.ticks = int(ticks)
        self.marker_every = max(1, int(marker_every))
        self.last_ns = 0
        self.cut = 0  # connections cut at the end (their client never took its queue)
        self._closed = False
        self._counter = _OverflowCounter(self)
        sdk_log = logging.getLogger(_SDK_LOGGER)
        sdk_log.addHandler(self._counter)
        if sdk_log.level == logging.NOTSET or sdk_log.level > logging.INFO:
            sdk_log.setLevel(logging.INFO)
        sdk_log.propagate = False  # counted here, not printed in the middle of the run
        self._latest: dict[str, tuple[bytes | dict, int]] = {}  # LATCHED topic -> (message, log time)
        self.resent = 0  # latest messages logged again for a viewer that joined
        self.playback = playback  # a PlaybackClock (replay): viewers may pause and set the speed
        self.context = foxglove.Context()
        extra = {}
        if playback is not None:  # Capability.PlaybackControl, with the bag's time range
            extra["playback_time_range"] = time_range or (0, 1)
        try:
            self.server = foxglove.start_server(
                name=name, host=host, port=port, context=self.context,
                server_listener=_Listener(self), message_backlog_size=backlog, **extra)
        except Exception as e:  # noqa: BLE001 - the SDK raises its own error types
            sdk_log.removeHandler(self._counter)
            why = (str(e).splitlines() or [type(e).__name__])[0].removeprefix("FoxgloveError: ")
            raise ConfigError(f"{flag}: cannot listen on {url_host(host)}:{port}: {why}") from None
        self.host = host
        self.port = int(self.server.port)
        self._watch = _ConnectionWatch(self.port)
        self.channels: dict[str, tuple[object, Callable[[bytes], int | None] | None]] = {}
        schemas: dict[str, object] = {}
        for spec in specs:
            type_name = spec.type_name
            if type_name not in schemas:
                schemas[type_name] = Schema(name=type_name, encoding="ros2msg",
                                            data=message_definition(type_name).encode("utf-8"))
            channel = Channel(spec.name, schema=schemas[type_name], message_encoding="cdr",
                              context=self.context)
            self.channels[spec.name] = (channel, topics.log_time_function(spec, self.period_ns))
        self.progress = Channel(PROGRESS_TOPIC, schema=_PROGRESS_SCHEMA, context=self.context)
        self.run_channel = Channel(RUN_TOPIC, schema={"type": "object", "title": "ei/Run"},
                                   context=self.context)
        if run_info is not None:
            self._latest[RUN_TOPIC] = (dict(run_info), 0)
        self._command_robot = {}
        for spec in specs:
            if spec.type_name == topics.TWIST_TYPE and spec.name.startswith("/robot_"):
                self._command_robot[spec.name] = int(spec.name.split("/")[1].split("_")[1])
        self.robots = len(self._command_robot)
        self._commands: list[bytes | None] = [None] * self.robots
        self._last_pucks: bytes | None = None

    # ------------------------------------------------------------------ address

    @property
    def url(self) -> str:
        host = "127.0.0.1" if self.host in ("0.0.0.0", "::") else self.host
        return f"ws://{url_host(host)}:{self.port}"

    # ------------------------------------------------------------------ logging

    def log(self, topic: str, data: bytes, log_ns: int | None = None) -> None:
        """One message of ``topic`` (its CDR bytes), at ``log_ns`` (default: the bag's log
        time of it).  Never raises for the message's sake: a stranger's bytes the stamp
        cannot be read from get the latest sim time."""
        entry = self.channels.get(topic)
        if entry is None:
            return
        channel, stamp = entry
        robot = self._command_robot.get(topic)
        if robot is not None:
            self._commands[robot] = data
        sinks = channel.has_sinks()
        if not sinks and topic not in _ALWAYS:
            return
        if log_ns is None:
            t = None
            if stamp is not None:
                try:
                    t = stamp(data)
                except (codecs.CodecError, ValueError, IndexError):
                    t = None
            log_ns = self.last_ns if t is None else t
        if log_ns > self.last_ns:
            self.last_ns = log_ns
        if topic in LATCHED:
            self._latest[topic] = (data, log_ns)
        if sinks:
            channel.log(data, log_time=log_ns)
            self.logged += 1
        if topic == topics.PUCK_POSES:
            self._last_pucks = data
            if (log_ns // self.period_ns) % self.marker_every == 0:
                self._log_progress(log_ns, done=False)
        elif topic == topics.SUMMARY:
            self._log_progress(self.last_ns, done=True)

    def progress_message(self, log_ns: int, done: bool) -> dict:
        """The ``/ei/progress`` message now: from the last ``/world/pucks`` (delivered =
        pucks in state 2) and each robot's last command (its method)."""
        delivered = pucks = 0
        if self._last_pucks is not None:
            try:
                _, _, poses = codecs.decode_pose_array(self._last_pucks)
                pucks = len(poses)
                delivered = int((poses[:, 2] == 2).sum())
            except (codecs.CodecError, ValueError):
                pass
        counts = dict.fromkeys(METHOD_NAMES.values(), 0)
        for data in self._commands:
            if data is None:
                continue
            try:
                counts[METHOD_NAMES[codecs.decode_command(data).method]] += 1
            except (codecs.CodecError, KeyError):
                pass
        n = max(1, sum(counts.values()))
        return {"tick": int(log_ns // self.period_ns), "ticks": self.ticks,
                "sim_time_s": log_ns / 1e9, "delivered": delivered, "pucks": pucks,
                "robots": self.robots, "done": done, "methods": counts,
                "shares": [{"method": k, "robots": v, "share": round(v / n, 4)}
                           for k, v in counts.items()]}

    def _log_progress(self, log_ns: int, done: bool) -> None:
        message = self.progress_message(log_ns, done)
        self._latest[PROGRESS_TOPIC] = (message, log_ns)
        if self.progress.has_sinks():
            self.progress.log(message, log_time=log_ns)
            self.logged += 1

    # ------------------------------------------------------------------ a viewer joins

    def _joined(self, topic: str) -> None:
        """A client subscribed to ``topic``: log its latest message again (a state: the
        other subscribers of that topic get the same message twice, which changes
        nothing drawn).  Before the run's first message there is nothing to send."""
        if self.playback is not None:  # a joining viewer learns if the replay is paused
            self._broadcast_playback()
        latest = self._latest.get(topic)
        if latest is None:
            return
        data, log_ns = latest
        if topic == PROGRESS_TOPIC:
            channel = self.progress
        elif topic == RUN_TOPIC:
            channel = self.run_channel
        else:
            channel = self.channels[topic][0]
        try:
            channel.log(data, log_time=log_ns)
        except Exception:  # noqa: BLE001 - a viewer's join must never break the run
            return
        with self._lock:
            self.resent += 1

    def _playback_request(self, request):
        """Foxglove's playback controls (and the built-in view's): pause, play, speed."""
        from foxglove.websocket import PlaybackCommand

        clock = self.playback
        if clock is None:
            return None
        clock.set(paused=request.playback_command == PlaybackCommand.Pause,
                  rate=request.playback_speed or None)
        return self._playback_state(request.request_id)

    def _playback_state(self, request_id: str | None = None):
        from foxglove.websocket import PlaybackState, PlaybackStatus

        clock = self.playback
        return PlaybackState(status=PlaybackStatus.Paused if clock.paused else PlaybackStatus.Playing,
                             current_time=int(clock.position_ns or 0), playback_speed=clock.rate,
                             did_seek=False, request_id=request_id)

    def _broadcast_playback(self) -> None:
        try:
            self.server.broadcast_playback_state(self._playback_state())
        except Exception:  # noqa: BLE001 - never break the replay for a viewer
            pass

    # ------------------------------------------------------------------ the tap

    def tap_node(self, node):
        """Log what ``node`` publishes and receives on the run's topics, before it goes
        on (publishers: ``publish(bytes)``; subscriptions: raw callbacks).  Call it
        before the node is added to an executor.  Returns the node."""
        from ei_ros.tap import tap_node

        return tap_node(node, self.channels, lambda then, topic, pad: self._tee(then, topic, pad=pad))

    def _tee(self, then: Callable[[bytes], object], topic: str, *,
             pad: bool) -> Callable[[bytes], object]:
        """A publish or callback that logs ``topic``'s message first.  ``pad``: what is
        published goes out as the subscribers (and the bag) receive it: rmw_fastrtps
        pads a serialized payload with zeros to a multiple of 4 bytes.

        The hot path (every message of the run goes through it, about 80 a tick at 39
        robots) does the least it can: topics nobody subscribed to cost one
        ``has_sinks`` call; only ``/clock`` (the latest sim time), the commands (each
        robot's method) and ``/world/pucks`` (deliveries) are looked at always."""
        channel, _ = self.channels[topic]
        has_sinks = channel.has_sinks
        log = self.log

        from ei_ros.tap import pad4

        def padded(data) -> bytes:
            return pad4(data) if pad else bytes(data)

        robot = self._command_robot.get(topic)
        if topic == topics.CLOCK:
            def tee(data):
                try:
                    self.last_ns = max(self.last_ns, codecs.header_stamp_ns(data))
                except (codecs.CodecError, TypeError):
                    pass
                if has_sinks():
                    log(topic, padded(data))
                return then(data)
        elif robot is not None or topic in _ALWAYS:
            def tee(data):
                if isinstance(data, (bytes, bytearray, memoryview)):
                    log(topic, padded(data))  # remembered: /ei/progress, a joining viewer
                return then(data)
        else:
            def tee(data):
                if has_sinks() and isinstance(data, (bytes, bytearray, memoryview)):
                    log(topic, padded(data))
                return then(data)
        return tee

    # ------------------------------------------------------------------ the end

    def stats(self) -> dict:
        with self._lock:
            subscribed = len(self.clients)
            return {"clients": max(subscribed, len(self._watch.peers)), "subscribed": subscribed,
                    "logged": self.logged, "overflowed": dict(self.overflowed), "cut": self.cut}

    def describe(self) -> str:
        """One line for the end of the run."""
        s = self.stats()
        text = (f"{s['clients']} client(s) ({s['subscribed']} subscribed), {s['logged']} "
                "messages sent")
        if s["overflowed"]:
            text += ("; outbox overflowed (oldest messages dropped for that client) for "
                     + ", ".join(f"{k} ({v}x)" for k, v in sorted(s["overflowed"].items())))
        else:
            text += ", no client fell behind"
        if s["cut"]:
            text += f"; {s['cut']} connection(s) of clients that stopped reading cut at the end"
        return text

    def close(self, linger_s: float = LINGER_S) -> None:
        """Stop the server; connected clients get ``linger_s`` to take what is queued."""
        if self._closed:
            return
        self._closed = True
        self._watch.poll()  # the clients still connected count too
        if self.subscriptions and linger_s > 0:
            time.sleep(linger_s)
        try:
            # foxglove-sdk's stop() waits until every client took what is queued for it:
            # a client that never reads would hold the end of the run forever.  So stop
            # in a thread, and cut the connections still open after STOP_WAIT_S.
            stopper = threading.Thread(target=self.server.stop, name="foxglove-stop", daemon=True)
            stopper.start()
            stopper.join(STOP_WAIT_S)
            if stopper.is_alive():
                self.cut = _cut_connections(self.port)
                stopper.join(STOP_WAIT_S)
        finally:
            self._watch.stop()
            logging.getLogger(_SDK_LOGGER).removeHandler(self._counter)

    def __enter__(self) -> "LiveServer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()



def _cut_connections(port: int) -> int:
    """Shut down this process's accepted TCP connections on ``port`` (the server's
    clients): /proc/net/tcp* gives their socket inodes, /proc/self/fd the descriptors."""
    import os
    import socket

    from ei_ros.dds import local_port, socket_rows

    inodes = {f[9] for f in socket_rows("tcp")
              if len(f) > 9 and local_port(f) == port and f[3] != "0A"}  # not LISTEN
    cut = 0
    for fd in os.listdir("/proc/self/fd"):
        try:
            target = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:[") and target[8:-1] in inodes:
            try:
                s = socket.socket(fileno=os.dup(int(fd)))
                try:
                    s.shutdown(socket.SHUT_RDWR)
                    cut += 1
                finally:
                    s.close()
            except OSError:
                pass
    return cut
