"""``ei-forage replay FILE.mcap``: republish a recorded run on its topics, with /clock
(:mod:`ei_sim.ros.replay` plays it), served live with ``--foxglove``/``--view``.

A truncated bag (a recorder killed mid-run) is replayed up to the cut, with one warning
line; ``--strict`` refuses it (exit 2).  A file that is not a bag, or topics the bag does
not have, give one error line and exit 2.
"""

from __future__ import annotations

import argparse
import sys

from ei_sim.cli.common import number
from ei_sim.cli.usage import fail
from ei_sim.live import options as live_options

__all__ = ["add_arguments", "run"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", metavar="FILE.mcap", help="a bag recorded by ei-forage launch --record")
    p.add_argument("--rate", type=number("a positive number"), default=1.0, metavar="R",
                   help="playback speed: recorded time / R (default 1, as recorded)")
    p.add_argument("--topics", nargs="+", default=None, metavar="TOPIC",
                   help="replay only these topics (default: all)")
    p.add_argument("--loop", action="store_true", help="start again at the end, until Ctrl-C")
    p.add_argument("--clock", action=argparse.BooleanOptionalAction, default=True,
                   help="publish /clock from the recording, also when --topics leaves it out "
                        "(default: yes)")
    p.add_argument("--delay", type=number("a number of seconds >= 0", allow_zero=True), default=0.5, metavar="SECONDS",
                   help="wait this long after creating the publishers, for discovery (default 0.5)")
    p.add_argument("--wait-for-subscribers", type=number("a number of seconds >= 0", allow_zero=True), default=None,
                   metavar="TIMEOUT", dest="wait_subscribers",
                   help="before playing, wait (at most TIMEOUT s) until every replayed topic "
                        "has a subscriber")
    p.add_argument("--wait-for-viewer", action="store_true", dest="wait_viewer",
                   help="with --foxglove/--view: start playing only once a viewer is "
                        "connected (Foxglove or the page)")
    p.add_argument("--strict", action="store_true", help="refuse a truncated bag (exit 2)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    live_options.add_arguments(p)


def run(args: argparse.Namespace) -> int:
    from ei_coordination.config import ConfigError
    from ei_msgs_py.bag.errors import DamagedBagError
    from ei_ros.dds import environment_domain_id

    from ei_sim.bags.summary import quiet_bag_log
    from ei_sim.live.playback import PlaybackClock
    from ei_sim.ros import replay

    try:
        live_options.check(args)  # a malformed --foxglove / --view address, before the bag
        environment_domain_id()  # the domain it will publish in: the user's
    except (ConfigError, ValueError) as e:
        return fail(str(e))
    quiet_bag_log()  # the truncation gets our one warning line, not the reader's too
    try:
        plan = replay.plan(args.bag, topics=args.topics, clock=args.clock, strict=args.strict)
    except replay.ReplayError as e:
        return fail(str(e))
    truncation = plan.truncation
    if isinstance(truncation, DamagedBagError):
        print(f"ei-forage: warning: {truncation}; replaying what precedes the damage",
              file=sys.stderr)
    elif truncation is not None:
        print(f"ei-forage: warning: bag truncated at byte {truncation.bytes_read} of "
              f"{truncation.file_size}: {truncation.messages_read} messages read; replaying "
              "what precedes the cut", file=sys.stderr)
    if args.wait_viewer and not live_options.wanted(args):
        return fail("--wait-for-viewer needs --foxglove or --view (a viewer to wait for)")
    clock = PlaybackClock(args.rate)
    try:  # the live servers (--foxglove, --view): bound before anything plays
        live = live_options.open_live(args, replay.topic_specs(plan), replay.bag_period_ns(plan.reader),
                                      quiet=args.quiet, run_info=_run_info(plan.reader),
                                      playback=clock, time_range=plan.time_range)
    except ConfigError as e:
        return fail(str(e))
    options = replay.Options(rate=args.rate, loop=args.loop, delay=args.delay,
                             wait_subscribers=args.wait_subscribers, wait_viewer=args.wait_viewer,
                             quiet=args.quiet)
    try:
        replay.play(plan, options, clock, live.server if live else None)
        return 0
    finally:
        if live is not None:
            live.close()
            if not args.quiet:
                print(live.report(), file=sys.stderr)


def _run_info(reader) -> dict:
    """The recorded run's ``/ei/run`` (selector, seed, ...) from the bag's custom data."""
    import json

    from ei_coordination.config import ConfigError, from_mapping

    custom = {}
    try:
        custom = reader.metadata().get("custom_data", {}) or {}
        cfg = from_mapping(json.loads(custom.get("ei.config", "{}")))
        seed = int(custom["ei.seed"]) if "ei.seed" in custom else None
        return live_options.run_info(cfg, seed, "replay")
    except (ConfigError, ValueError, TypeError, AttributeError, KeyError, OSError):
        return {"source": "replay", "seed": custom.get("ei.seed") if isinstance(custom, dict) else None}
