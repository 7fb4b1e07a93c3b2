"""The live flags of ``launch``, ``demo`` and ``replay`` (``--foxglove``, ``--view``) and
the servers they start, checked and bound before any ROS process starts (a port in use
or a malformed address is one line and exit status 2)."""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass

from ei_coordination.config import ConfigError

from ei_sim.live.address import (DEFAULT_HOST, FOXGLOVE_PORT, VIEW_PORT, parse_address)

__all__ = ["Live", "add_arguments", "check", "open_live", "open_for_trial", "run_info", "LAYOUT"]

LAYOUT = "docs/foxglove/layout.json"


def add_arguments(p: argparse.ArgumentParser, *, view: bool = True) -> None:
    p.add_argument("--foxglove", nargs="?", const=f"{DEFAULT_HOST}:{FOXGLOVE_PORT}", default=None,
                   metavar="[HOST:]PORT",
                   help=f"serve the run live over the Foxglove WebSocket protocol (default "
                        f"{DEFAULT_HOST}:{FOXGLOVE_PORT}; port 0: a free one); open "
                        f"{LAYOUT} in Foxglove and connect to ws://localhost:PORT")
    p.add_argument("--foxglove-backlog", type=int, default=1024, metavar="N",
                   help="messages queued per Foxglove client before the oldest are dropped "
                        "for it (default 1024, the SDK's)")
    if view:
        p.add_argument("--view", nargs="?", const=f"{DEFAULT_HOST}:{VIEW_PORT}", default=None,
                       metavar="[HOST:]PORT",
                       help=f"also serve the built-in web view of the run (default "
                            f"{DEFAULT_HOST}:{VIEW_PORT}); implies --foxglove")


@dataclass
class Live:
    """The servers of one run; :meth:`close` stops them (view first)."""

    server: object  # LiveServer
    view: object | None = None  # ViewServer

    def close(self) -> None:
        if self.view is not None:
            self.view.close()
        self.server.close()

    def report(self) -> str:
        return f"ei-forage: live: {self.server.describe()}"


def wanted(args: argparse.Namespace) -> bool:
    return getattr(args, "foxglove", None) is not None or getattr(args, "view", None) is not None


def check(args: argparse.Namespace) -> tuple[tuple[str, int] | None, tuple[str, int] | None]:
    """The parsed addresses (ConfigError on a malformed one), before anything starts."""
    fox = args.foxglove
    view = getattr(args, "view", None)
    if fox is None and view is not None:
        fox = f"{DEFAULT_HOST}:{FOXGLOVE_PORT}"
    fox_addr = None if fox is None else parse_address(fox, "--foxglove", FOXGLOVE_PORT)
    backlog = getattr(args, "foxglove_backlog", 1024)
    if not 1 <= backlog <= 1_000_000:
        raise ConfigError(f"--foxglove-backlog must be in 1-1000000, got {backlog}")
    view_addr = None if view is None else parse_address(view, "--view", VIEW_PORT)
    return fox_addr, view_addr


def open_live(args: argparse.Namespace, specs, period_ns: int, *, ticks: int = 0,
              quiet: bool = False, run_info: dict | None = None, playback=None,
              time_range: tuple[int, int] | None = None) -> Live | None:
    """Start the servers the flags ask for (None if none); ConfigError if one cannot
    listen.  Prints where they are on stderr."""
    fox_addr, view_addr = check(args)
    if fox_addr is None:
        return None
    from ei_sim.live.server import LiveServer

    server = LiveServer(*fox_addr, specs, period_ns, ticks=ticks,
                        backlog=getattr(args, "foxglove_backlog", 1024), run_info=run_info,
                        playback=playback, time_range=time_range)
    view = None
    if view_addr is not None:
        from ei_sim.live.view import ViewServer

        try:
            view = ViewServer(*view_addr, server.url)
        except BaseException:
            server.close(linger_s=0)
            raise
    live = Live(server, view)
    if not quiet:
        print(f"ei-forage: live: Foxglove WebSocket on {server.url} (layout {LAYOUT})",
              file=sys.stderr, flush=True)
        if view is not None:
            print(f"ei-forage: live: watch the run at {view.url}", file=sys.stderr, flush=True)
    return live


def open_for_trial(args: argparse.Namespace, cfg) -> Live | None:
    """:func:`open_live` for the topics of a trial of ``cfg`` (launch, demo)."""
    from ei_msgs_py import codecs, topics

    return open_live(args, topics.run_topics(cfg.robots), codecs.dt_ns(cfg.world.dt),
                     ticks=cfg.ticks, run_info=run_info(cfg, getattr(args, "seed", None), "launch"))


def run_info(cfg, seed, source: str) -> dict:
    """The ``/ei/run`` message: what the page shows beside the arena."""
    from ei_coordination.selectors.acim import thresholds_world

    return {"source": source, "selector": cfg.selector, "seed": seed, "robots": cfg.robots,
            "cost": cfg.cost.scenario, "duration_s": cfg.duration_s, "world": thresholds_world(cfg),
            "ticks": cfg.ticks}
