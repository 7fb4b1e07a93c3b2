"""``ei-forage view --connect ws://HOST:PORT``: serve the built-in live view of a run
(:mod:`ei_sim.live.view`) for a Foxglove WebSocket server started elsewhere
(``ei-forage launch --foxglove``, ``ei-forage replay --foxglove``), until Ctrl-C.

``ei-forage launch --view`` serves the same page from the run's own process."""

from __future__ import annotations

import argparse
import signal
import sys
import time

from ei_coordination.config import ConfigError

from ei_sim.live.address import DEFAULT_HOST, FOXGLOVE_PORT, VIEW_PORT, parse_address, parse_ws_url

__all__ = ["add_arguments", "run"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--connect", default=f"ws://{DEFAULT_HOST}:{FOXGLOVE_PORT}", metavar="URL",
                   help=f"the run's Foxglove WebSocket server (default ws://{DEFAULT_HOST}:"
                        f"{FOXGLOVE_PORT})")
    p.add_argument("--listen", default=f"{DEFAULT_HOST}:{VIEW_PORT}", metavar="[HOST:]PORT",
                   help=f"where to serve the page (default {DEFAULT_HOST}:{VIEW_PORT}; 0: a free port)")


def run(args: argparse.Namespace) -> int:
    from ei_sim.cli.usage import fail
    from ei_sim.live.view import ViewServer

    try:
        url = parse_ws_url(args.connect)
        host, port = parse_address(args.listen, "--listen", VIEW_PORT)
        server = ViewServer(host, port, url, flag="--listen")
    except ConfigError as e:
        return fail(str(e))
    # Ctrl-C stops it even when it was started with SIGINT ignored (a child inherits an
    # ignored SIGINT, and Python then installs no KeyboardInterrupt of its own)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    print(f"ei-forage: view: open {server.url} (drawing {url}); Ctrl-C to stop",
          file=sys.stderr, flush=True)
    try:
        while True:
            time.sleep(0.2)
    except KeyboardInterrupt:
        pass
    finally:
        server.close()
    return 0
