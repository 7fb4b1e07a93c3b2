"""``ei-forage demo``: the quick start, a short recorded ROS 2 trial.

``ei-forage launch`` with modest defaults: 5 robots learning with EI for 120 simulated
seconds, lockstep, recorded to ``out/demo.mcap`` (open it in Foxglove: the
``/world/markers`` MarkerArray shows the arena, the pucks and the robots coloured by
the coordination method they are using).  Takes well under a minute.  Every
``launch`` flag works here too and overrides these defaults.

With ``--realtime`` (``make demo DEMO_ARGS=--realtime``) the run is also served live:
the Foxglove WebSocket on ws://127.0.0.1:8765 and the built-in view, whose URL is
printed (http://127.0.0.1:8080/), unless ``--foxglove`` / ``--view`` say otherwise.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ei_sim.cli import launch
from ei_sim.live.address import DEFAULT_HOST, VIEW_PORT

DEFAULT_BAG = "out/demo.mcap"


def add_arguments(p: argparse.ArgumentParser) -> None:
    launch.add_arguments(p)
    # a 2-minute demo reports deliveries at 1 and 2 minutes
    p.set_defaults(selector="ei", record=DEFAULT_BAG, _default_duration=120.0,
                   set=["checkpoints_s=[60.0, 120.0]"])
    _demo_help(p)


#: the demo's own defaults, stated in its --help instead of launch's
_DEMO_DEFAULTS = {"selector": "default ei", "duration": "default 120",
                  "record": f"default {DEFAULT_BAG}, which each demo replaces",
                  "set": "default: checkpoints_s=[60.0, 120.0]"}


def _demo_help(p: argparse.ArgumentParser) -> None:
    """Each flag whose default the demo changes says the demo's default, not launch's."""
    import re

    for action in p._actions:
        if action.dest not in _DEMO_DEFAULTS or action.help is None:
            continue
        text = re.sub(r"\s*\(default[^()]*\)\s*$", "", action.help)
        action.help = f"{text} ({_DEMO_DEFAULTS[action.dest]})"


def run(args: argparse.Namespace) -> int:
    if args.realtime and args.foxglove is None and args.view is None:
        args.view = f"{DEFAULT_HOST}:{VIEW_PORT}"  # watch it live: the URL is printed
    if args.record == DEFAULT_BAG:  # the demo's own bag: each demo replaces the last one's
        Path(DEFAULT_BAG).parent.mkdir(parents=True, exist_ok=True)
        args.force = True
    return launch.run(args)
