"""Republish a recorded run on its original topics (``ei-forage replay``, whose flags and
one-line errors are in :mod:`ei_sim.cli.replay`).

What ``ros2 bag play --clock`` does, for this project's bags and without rosbag2: one
rclpy node, one publisher per recorded topic with the QoS the bag says was offered
(its ``offered_qos_profiles`` channel metadata), and the recorded CDR bytes published
as they are (``Publisher.publish(bytes)``: nothing is deserialized or re-encoded).
Messages go out in log-time order, spaced as recorded divided by ``--rate``.  The
recorded ``/clock`` messages are republished with the rest (also when ``--topics``
leaves ``/clock`` out, unless ``--no-clock``), so nodes with ``use_sim_time`` follow
the recording's time; a bag without ``/clock`` gets one synthesized from its log times.

Why a plain loop and no executor: the node only publishes, so there is nothing to
spin; the loop sleeps until each message's due time.  SIGINT and SIGTERM end the
loop between two messages, then every publisher is given a moment to have its
reliable messages acknowledged and the node is destroyed (a clean stop, exit 0).

:func:`plan` reads and checks the bag, and raises :class:`ReplayError` on what cannot be
replayed: a file that is not a bag, topics the bag does not have, a type not installed,
a truncated bag when ``strict`` (the command line makes that one line and exit 2); a
truncated bag (a recorder killed mid-run) is otherwise replayed up to the cut, the plan
saying where.  :func:`play` publishes it.  Nothing here knows the live view: a viewer
is handed in as an object that logs what is published (``--foxglove``), with the
clock it may pause.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from typing import Iterator

from ei_msgs_py.qos import Qos, to_rclpy

__all__ = ["Options", "Plan", "ReplayError", "ReplayStats", "bag_period_ns", "plan", "play",
           "qos_from_offered", "topic_specs"]


class ReplayError(Exception):
    """A bag that cannot be replayed, in one line (the command line's error)."""


# ------------------------------------------------------------------ QoS


# rosbag2's default when a bag does not say what was offered
_DEFAULT_OFFER = Qos(depth=10)


def qos_from_offered(text: str) -> Qos:
    """One offer for a replayed topic from its ``offered_qos_profiles`` YAML.

    Several recorded publishers may have offered different QoS; the replay offers what
    every one of their subscribers could match: reliable (resp. transient_local) only
    if all offers were, the largest depth.  Unreadable metadata: reliable, volatile,
    keep_last 10 (rosbag2's default).
    """
    import yaml

    try:
        value = yaml.safe_load(text) if text else None
    except yaml.YAMLError:
        value = None
    profiles = [v for v in value if isinstance(v, dict)] if isinstance(value, list) else []
    if not profiles:
        return _DEFAULT_OFFER
    reliable = all(p.get("reliability") == "reliable" for p in profiles)
    transient = all(p.get("durability") == "transient_local" for p in profiles)
    keep_all = any(p.get("history") == "keep_all" for p in profiles)
    depths = [p.get("depth") for p in profiles if isinstance(p.get("depth"), int)]
    depth = max([d for d in depths if d > 0] or [10])
    return Qos("reliable" if reliable else "best_effort",
               "transient_local" if transient else "volatile",
               "keep_all" if keep_all else "keep_last", depth)


# ------------------------------------------------------------------ playback


@dataclass
class Plan:
    """A bag checked for replay: what :func:`play` publishes."""

    reader: object  # the open BagReader
    info: dict  # topic -> its TopicInfo
    wanted: list[str]  # the topics to publish, /clock included unless left out
    types: dict  # topic -> its rclpy message class
    synth_clock: bool  # no /clock in the bag: one is made from the log times
    total: int  # messages to publish in one pass
    span_s: float  # recorded seconds
    time_range: tuple[int, int] | None  # the bag's log times (ns)
    truncation: object | None  # where a cut or damaged bag stops (replayed up to it)


@dataclass(frozen=True)
class Options:
    """How to play (the command line's flags)."""

    rate: float = 1.0
    loop: bool = False
    delay: float = 0.5
    wait_subscribers: float | None = None
    wait_viewer: bool = False
    quiet: bool = False


@dataclass
class ReplayStats:
    published: int = 0
    loops: int = 0
    stopped: bool = False
    wall_s: float = 0.0


def _sleep_until(deadline: float) -> None:
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            return
        time.sleep(min(left, 0.2))


def _play(messages: Iterator, pubs: dict, clock_pub, clock,
          synth_clock: bool, stats: ReplayStats, live=None) -> None:
    """Publish one pass of the bag, on time (``clock``: a PlaybackClock, which a viewer
    may pause or speed up)."""
    from ei_msgs_py import codecs

    clock.restart()
    last_clock = None
    for topic, _type, log_ns, data in messages:
        clock.wait(log_ns)
        if synth_clock and log_ns != last_clock:
            clock_pub.publish(codecs.encode_clock(log_ns))
            last_clock = log_ns
        pub = pubs.get(topic)
        if pub is not None:
            if live is not None:  # --foxglove: the bag's bytes at the bag's log time
                live.log(topic, bytes(data), log_ns)
            pub.publish(data)
            stats.published += 1


def plan(bag, *, topics: list[str] | None = None, clock: bool = True, strict: bool = False) -> Plan:
    """Open ``bag`` and check it can be replayed on ``topics`` (None: all), with the
    recorded (or a synthesized) ``/clock`` when ``clock``; :class:`ReplayError` if not."""
    from ei_msgs_py.bag import open_bag
    from ei_msgs_py.bag.errors import BagError, TruncatedBagError

    from ei_msgs_py import topics as topic_names

    try:
        reader = open_bag(bag, strict=strict)
        info = reader.topic_info()
        if strict:
            reader.raise_if_truncated()
    except TruncatedBagError as e:
        raise ReplayError(f"{e} (--strict)" if strict else str(e)) from None
    except BagError as e:
        raise ReplayError(str(e)) from None
    except OSError as e:
        raise ReplayError(f"cannot read {bag}: {e.strerror or e}") from None
    if not info:
        raise ReplayError(f"bag {reader.path} has no topics to replay")
    wanted = list(info) if topics is None else list(dict.fromkeys(topics))
    missing = [t for t in wanted if t not in info]
    if missing:
        raise ReplayError(f"topics not in bag {reader.path}: {', '.join(missing)}; available: "
                          f"{', '.join(sorted(info))}")
    has_clock = topic_names.CLOCK in info
    if clock and has_clock and topic_names.CLOCK not in wanted:
        wanted.append(topic_names.CLOCK)
    types = _message_types(info, wanted)
    truncation = reader.truncation()
    total = sum(info[t].message_count for t in wanted)
    span = reader.time_range_ns
    return Plan(reader, info, wanted, types, synth_clock=bool(clock and not has_clock),
                total=total, span_s=0.0 if span is None else (span[1] - span[0]) / 1e9,
                time_range=span, truncation=truncation)


def _message_types(info: dict, wanted: list[str]) -> dict:
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.validate_topic_name import validate_topic_name

    from ei_msgs_py import topics as topic_names

    types = {}
    for t in wanted:
        try:
            validate_topic_name(t)
        except InvalidTopicNameException:  # a damaged bag's channel, say
            raise ReplayError(f"cannot replay topic {t[:60]!r}: not a valid ROS 2 topic name") from None
        try:
            types[t] = topic_names.message_class(info[t].type_name)
        except (ImportError, AttributeError, ValueError):
            raise ReplayError(f"cannot replay {t}: message type {info[t].type_name!r} is not "
                              "installed in this environment") from None
    return types


def topic_specs(p: Plan) -> list:
    """The replayed topics as the live server takes them."""
    from ei_msgs_py import topics as topic_names

    return [topic_names.TopicSpec(t, p.info[t].type_name, _DEFAULT_OFFER, "", "", "") for t in p.wanted]


def bag_period_ns(reader) -> int:
    """The recorded trial's dt (its config in the bag), 0.1 s when the bag does not say."""
    import json

    from ei_msgs_py import codecs

    try:
        cfg = json.loads(reader.metadata().get("custom_data", {}).get("ei.config", "{}"))
        return codecs.dt_ns(float(cfg.get("world", {}).get("dt", 0.1)))
    except (ValueError, TypeError, AttributeError, OSError):
        return codecs.dt_ns(0.1)


def _wait_for_viewer(live, quiet: bool) -> None:
    """``--wait-for-viewer``: until a client subscribed to the live server (Ctrl-C ends it)."""
    if not quiet:
        print(f"replay: waiting for a viewer on {live.url} (--wait-for-viewer) ...",
              file=sys.stderr, flush=True)
    while not live.stats()["clients"]:
        time.sleep(0.05)
    time.sleep(0.2)  # its other subscriptions of the same request
    if not quiet:
        print("replay: a viewer is connected; playing", file=sys.stderr, flush=True)


def play(p: Plan, options: Options, clock, live=None) -> ReplayStats:
    """Play the bag of ``p`` on time (``clock``: a :class:`~ei_sim.live.playback.PlaybackClock`
    or what behaves as one); ``live``: a viewer's server, which logs each message first
    (``log(topic, data, log_ns)``) and counts its clients (``stats()``, ``url``)."""
    from ei_msgs_py import topics as topic_names
    from ei_ros.dds import adopt_log_profile
    from ei_ros.process import Interrupted, RosProcess
    from rclpy.duration import Duration
    from rclpy.node import Node

    adopt_log_profile()  # Fast DDS's own log to fastdds.log, not among our lines on stderr
    stats = ReplayStats()
    try:
        # a signal raises Interrupted wherever the publishing loop is (it blocks in sleeps)
        with RosProcess("replay", interrupt=True) as proc:
            node = proc.add(Node("ei_replay", context=proc.context, start_parameter_services=False,
                                 enable_rosout=False))
            pubs = {t: node.create_publisher(p.types[t], t, to_rclpy(
                qos_from_offered(p.info[t].offered_qos_profiles))) for t in p.wanted}
            clock_pub = None
            if p.synth_clock:
                clock_pub = node.create_publisher(topic_names.message_class(topic_names.CLOCK_TYPE),
                                                  topic_names.CLOCK, to_rclpy(Qos(depth=100)))
            if not options.quiet:
                print(f"replay: {p.reader.path}: {p.total} messages on {len(p.wanted)} topics, "
                      f"{p.span_s:.1f} s recorded, rate {options.rate:g}"
                      + (" (looping)" if options.loop else ""), file=sys.stderr)
            if options.wait_subscribers is not None:  # a topic with nothing to play: no wait
                _wait_for_subscribers({t: pub for t, pub in pubs.items() if p.info[t].message_count},
                                      options.wait_subscribers, options.quiet)
            _sleep_until(time.monotonic() + options.delay)
            if options.wait_viewer and live is not None:
                _wait_for_viewer(live, options.quiet)
            t0 = time.monotonic()
            try:
                while True:
                    _play(p.reader.iter_messages(p.wanted), pubs, clock_pub, clock, p.synth_clock,
                          stats, live)
                    stats.loops += 1
                    if not options.loop:
                        break
            except Interrupted:
                stats.stopped = True
            stats.wall_s = time.monotonic() - t0
            # let reliable readers acknowledge the last messages before the publishers go
            try:
                deadline = time.monotonic() + 2.0
                for pub in list(pubs.values()) + ([clock_pub] if clock_pub else []):
                    left = deadline - time.monotonic()
                    if left <= 0:
                        break
                    pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))
            except Interrupted:
                pass
    except Interrupted:
        stats.stopped = True
    if not options.quiet:
        how = "stopped (signal) after" if stats.stopped else "done:"
        print(f"replay: {how} {stats.published} messages in {stats.wall_s:.1f} s"
              + (f", {stats.loops} full passes" if options.loop else ""), file=sys.stderr)
    return stats


def _wait_for_subscribers(pubs: dict, timeout: float, quiet: bool) -> None:
    """Until every publisher has matched at least one subscription, or ``timeout``."""
    end = time.monotonic() + timeout
    while True:
        lonely = [t for t, p in pubs.items() if p.get_subscription_count() == 0]
        if not lonely:
            return
        if time.monotonic() >= end:
            if not quiet:
                print(f"replay: no subscriber after {timeout:g} s on {len(lonely)} topics "
                      f"(e.g. {lonely[0]}); playing anyway", file=sys.stderr)
            return
        time.sleep(0.05)
