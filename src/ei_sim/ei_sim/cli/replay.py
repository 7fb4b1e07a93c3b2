"""``ei-forage replay FILE.mcap``: republish a recorded run on its topics, with /clock
(:mod:`ei_sim.ros.replay`)."""

from __future__ import annotations

import argparse

from ei_sim.cli.common import number
from ei_sim.live import options as live_options
from ei_sim.ros.replay import run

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
