"""``ei-forage robots``: this host runs some of a trial's robots for a simulator on another
host (:func:`ei_sim.ros.hosts.run_robot_host`; docs/hosts.md).  The trial's config and
seed come from the simulator; every input is checked before anything starts."""

from __future__ import annotations

import argparse
import sys

from ei_coordination.config import ConfigError
from ei_ros.dds import MAX_DOMAIN_ID

from ei_sim.auth import key_for_run
from ei_sim.cli.common import number
from ei_sim.hosts import check_peers_reachable, parse_ids, parse_peers


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = ("Run some of a trial's robots on this host, for the simulator started "
                     "elsewhere with `ei-forage launch --remote-robots IDS --domain-id D`. "
                     "The trial's config and seed come from the simulator; exits 0 when the "
                     "trial is over, 2 when refused, 1 when the simulator cannot be heard.")
    p.add_argument("--ids", required=True, metavar="IDS",
                   help="the robots this host runs, e.g. 20-38 or 0,2,4 (one of the ranges "
                        "the simulator's --remote-robots expects)")
    p.add_argument("--domain-id", type=int, required=True, metavar="ID",
                   help="ROS domain id of the run (the simulator's --domain-id)")
    p.add_argument("--peers", default=None, metavar="HOST,...",
                   help="discover exactly these hosts (the simulator's, ROS_STATIC_PEERS) "
                        "instead of the whole subnet")
    p.add_argument("--sim-timeout", type=number("a number of seconds > 0"), default=30.0,
                   metavar="SECONDS",
                   help="give up when nothing is heard from the simulator for this long, "
                        "before or during the trial (default 30)")
    p.add_argument("--executor", choices=("events", "single"), default="events",
                   help="rclpy executor (default events)")
    p.add_argument("--robot-clock", action=argparse.BooleanOptionalAction, default=True,
                   help="robot nodes follow /clock (use_sim_time; default true)")
    p.add_argument("--key-file", default=None, metavar="PATH",
                   help="the run's shared key (`ei-forage keygen PATH`, the simulator's "
                        "--key-file; default: $EI_FORAGING_KEY_FILE); required unless --insecure")
    p.add_argument("--insecure", action="store_true",
                   help="run without a key: nothing is authenticated, anyone on the network "
                        "can take part (a warning says so)")
    p.add_argument("--verbose", "-v", action="store_true",
                   help="say on stderr when the request went out, was accepted, the trial ended")


def validate(args: argparse.Namespace) -> tuple[list[int], list[str] | None, bytes | None]:
    ids = parse_ids(args.ids, "--ids")
    if not 0 <= args.domain_id <= MAX_DOMAIN_ID:
        raise ConfigError(f"--domain-id must be in 0-{MAX_DOMAIN_ID}, got {args.domain_id}")
    if args.sim_timeout > 3600:
        raise ConfigError(f"--sim-timeout must be in (0, 3600] seconds, got {args.sim_timeout}")
    peers = None
    if args.peers is not None:
        peers = parse_peers(args.peers)
        check_peers_reachable(peers, args.domain_id)
    key = key_for_run(args.key_file, args.insecure, "ei-forage robots")
    return ids, peers, key


def run(args: argparse.Namespace) -> int:
    from ei_sim.cli.usage import fail

    try:
        ids, peers, key = validate(args)
    except ConfigError as e:
        return fail(str(e))
    if key is None:
        print(INSECURE_WARNING, file=sys.stderr, flush=True)
    from ei_sim.ros.hosts import HostError, run_robot_host

    try:
        return run_robot_host(ids, args.domain_id, key=key, peers=peers,
                              sim_timeout_s=args.sim_timeout, executor=args.executor,
                              sim_time=args.robot_clock, verbose=args.verbose)
    except HostError as e:
        print(f"ei-forage: error: {e}", file=sys.stderr, flush=True)
        return e.status


INSECURE_WARNING = ("ei-forage: warning: --insecure: the hosts' messages are not "
                    "authenticated; anyone on the network can join, forge or end this run")
