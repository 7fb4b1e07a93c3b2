"""Republish a recorded run on its original topics (``ei-forage replay``, whose flags are in
:mod:`ei_sim.cli.replay`).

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

A truncated bag (a recorder killed mid-run) is replayed up to the cut, with one warning
line; ``--strict`` refuses it (exit 2).  A file that is not a bag, or topics the bag does
not have, give one error line and exit 2.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from typing import Iterator

from ei_msgs_py.qos import Qos, to_rclpy

__all__ = ["run", "qos_from_offered", "ReplayStats"]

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


def run(args: argparse.Namespace) -> int:
    from ei_msgs_py.bag import open_bag
    from ei_msgs_py.bag.errors import BagError, DamagedBagError, TruncatedBagError

    from ei_msgs_py import topics as topic_names
    from ei_sim.bags.summary import quiet_bag_log
    from ei_sim.cli.main import fail

    from ei_coordination.config import ConfigError
    from ei_sim.live import options as live_options

    try:
        live_options.check(args)  # a malformed --foxglove / --view address, before the bag
    except ConfigError as e:
        return fail(str(e))
    quiet_bag_log()  # the truncation gets our one warning line, not the reader's too
    try:
        reader = open_bag(args.bag, strict=args.strict)
        info = reader.topic_info()
        if args.strict:
            reader.raise_if_truncated()
    except TruncatedBagError as e:
        return fail(f"{e} (--strict)" if args.strict else str(e))
    except BagError as e:
        return fail(str(e))
    except OSError as e:
        return fail(f"cannot read {args.bag}: {e.strerror or e}")
    if not info:
        return fail(f"bag {reader.path} has no topics to replay")
    wanted = list(info) if args.topics is None else list(dict.fromkeys(args.topics))
    missing = [t for t in wanted if t not in info]
    if missing:
        return fail(f"topics not in bag {reader.path}: {', '.join(missing)}; available: "
                    f"{', '.join(sorted(info))}")
    has_clock = topic_names.CLOCK in info
    if args.clock and has_clock and topic_names.CLOCK not in wanted:
        wanted.append(topic_names.CLOCK)
    synth_clock = bool(args.clock and not has_clock)

    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.validate_topic_name import validate_topic_name

    types = {}
    for t in wanted:
        try:
            validate_topic_name(t)
        except InvalidTopicNameException:  # a damaged bag's channel, say
            return fail(f"cannot replay topic {t[:60]!r}: not a valid ROS 2 topic name")
        try:
            types[t] = topic_names.message_class(info[t].type_name)
        except (ImportError, AttributeError, ValueError):
            return fail(f"cannot replay {t}: message type {info[t].type_name!r} is not "
                        "installed in this environment")
    truncation = reader.truncation()
    if isinstance(truncation, DamagedBagError):
        print(f"ei-forage: warning: {truncation}; replaying what precedes the damage",
              file=sys.stderr)
    elif truncation is not None:
        print(f"ei-forage: warning: bag truncated at byte {truncation.bytes_read} of "
              f"{truncation.file_size}: {truncation.messages_read} messages read; replaying "
              "what precedes the cut", file=sys.stderr)
    total = sum(info[t].message_count for t in wanted)
    span = reader.time_range_ns
    span_s = 0.0 if span is None else (span[1] - span[0]) / 1e9

    if args.wait_viewer and not live_options.wanted(args):
        return fail("--wait-for-viewer needs --foxglove or --view (a viewer to wait for)")
    from ei_sim.live.playback import PlaybackClock

    clock = PlaybackClock(args.rate)
    try:  # the live servers (--foxglove, --view): bound before anything plays
        live = live_options.open_live(args, _live_specs(info, wanted), _bag_period_ns(reader),
                                      quiet=args.quiet, run_info=_run_info(reader),
                                      playback=clock, time_range=span)
    except ConfigError as e:
        return fail(str(e))
    try:
        return _replay(args, reader, info, wanted, types, synth_clock, total, span_s,
                       live.server if live else None, clock)
    finally:
        if live is not None:
            live.close()
            if not args.quiet:
                print(live.report(), file=sys.stderr)


def _live_specs(info: dict, wanted: list[str]) -> list:
    from ei_msgs_py import topics as topic_names

    return [topic_names.TopicSpec(t, info[t].type_name, _DEFAULT_OFFER, "", "", "") for t in wanted]


def _bag_period_ns(reader) -> int:
    """The recorded trial's dt (its config in the bag), 0.1 s when the bag does not say."""
    import json

    from ei_msgs_py import codecs

    try:
        cfg = json.loads(reader.metadata().get("custom_data", {}).get("ei.config", "{}"))
        return codecs.dt_ns(float(cfg.get("world", {}).get("dt", 0.1)))
    except (ValueError, TypeError, AttributeError, OSError):
        return codecs.dt_ns(0.1)


def _run_info(reader) -> dict:
    """The recorded run's ``/ei/run`` (selector, seed, ...) from the bag's custom data."""
    import json

    from ei_coordination.config import ConfigError, from_mapping
    from ei_sim.live.options import run_info

    custom = {}
    try:
        custom = reader.metadata().get("custom_data", {}) or {}
        cfg = from_mapping(json.loads(custom.get("ei.config", "{}")))
        seed = int(custom["ei.seed"]) if "ei.seed" in custom else None
        return run_info(cfg, seed, "replay")
    except (ConfigError, ValueError, TypeError, AttributeError, KeyError, OSError):
        return {"source": "replay", "seed": custom.get("ei.seed") if isinstance(custom, dict) else None}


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


def _replay(args, reader, info, wanted, types, synth_clock, total, span_s, live, clock) -> int:
    """Play the bag (after :func:`run` checked everything); ``live``: --foxglove's server."""
    from ei_msgs_py import topics as topic_names
    from ei_ros.process import Interrupted, RosProcess
    from rclpy.duration import Duration
    from rclpy.node import Node

    stats = ReplayStats()
    try:
        # a signal raises Interrupted wherever the publishing loop is (it blocks in sleeps)
        with RosProcess("replay", interrupt=True) as proc:
            node = proc.add(Node("ei_replay", context=proc.context, start_parameter_services=False,
                                 enable_rosout=False))
            pubs = {t: node.create_publisher(types[t], t, to_rclpy(
                qos_from_offered(info[t].offered_qos_profiles))) for t in wanted}
            clock_pub = None
            if synth_clock:
                clock_pub = node.create_publisher(topic_names.message_class(topic_names.CLOCK_TYPE),
                                                  topic_names.CLOCK, to_rclpy(Qos(depth=100)))
            if not args.quiet:
                print(f"replay: {reader.path}: {total} messages on {len(wanted)} topics, "
                      f"{span_s:.1f} s recorded, rate {args.rate:g}"
                      + (" (looping)" if args.loop else ""), file=sys.stderr)
            if args.wait_subscribers is not None:
                _wait_for_subscribers(pubs, args.wait_subscribers, args.quiet)
            _sleep_until(time.monotonic() + args.delay)
            if args.wait_viewer and live is not None:
                _wait_for_viewer(live, args.quiet)
            t0 = time.monotonic()
            try:
                while True:
                    _play(reader.iter_messages(wanted), pubs, clock_pub, clock, synth_clock,
                          stats, live)
                    stats.loops += 1
                    if not args.loop:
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
    if not args.quiet:
        how = "stopped (signal) after" if stats.stopped else "done:"
        print(f"replay: {how} {stats.published} messages in {stats.wall_s:.1f} s"
              + (f", {stats.loops} full passes" if args.loop else ""), file=sys.stderr)
    return 0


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
