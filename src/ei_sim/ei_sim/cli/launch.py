"""``ei-forage launch``: one trial as a ROS 2 node graph (:mod:`ei_sim.ros.launch`); every
input is checked before any process starts."""

from __future__ import annotations

import argparse
import sys

from ei_coordination.config import ConfigError, TrialConfig
from ei_coordination.selectors import get as selector_spec, load_needs
from ei_ros.dds import MAX_DOMAIN_ID, domain_range

from ei_sim.cli.common import add_trial_arguments, config_from_args, progress_bar
from ei_sim.live import options as live_options
from ei_sim.ros.launch import (
    JoinTimeout,
    LaunchError,
    LaunchInterrupted,
    check_record_path,
    default_processes,
    default_sim_robots,
    launch_trial,
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_trial_arguments(p)
    p.add_argument("--processes", "-P", type=int, default=None, metavar="P",
                   help="robot processes (containers); the robots not in the simulator's "
                        "process are split over them (default: one per core but one, at least 1)")
    p.add_argument("--sim-robots", default="auto", metavar="K|auto",
                   help="robot nodes in the simulator's own process, whose messages never "
                        "leave it (default auto: 1.25 times an even share, "
                        "docs/ros.md; 0: every robot in a container)")
    p.add_argument("--realtime", action="store_true",
                   help="step at a fixed wall rate (dt); late commands are dropped "
                        "(default: lockstep, reproducible, as fast as possible)")
    p.add_argument("--record", metavar="FILE.mcap", default=None,
                   help="record every topic to a rosbag2-compatible MCAP file (an existing "
                        "file is refused unless --force)")
    p.add_argument("--force", action="store_true",
                   help="with --record: replace an existing file of that name")
    p.add_argument("--recorder", choices=("composed", "process"), default="composed",
                   help="with --record: composed (default): the bag made from the messages the "
                        "simulator's process sends and gets, by a writer process they are piped "
                        "to, with no DDS reader of its own; process: the recorder node in a "
                        "process of its own, subscribed to every topic (docs/ros.md)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--dead-timeout", type=float, default=10.0, metavar="SECONDS",
                   help="lockstep: a robot silent this long (wall) is declared dead (default 10)")
    p.add_argument("--graph-timeout", type=float, default=60.0, metavar="SECONDS",
                   help="give up if the graph is not up after this long (default 60); in a "
                        "random domain, start over once in another first")
    p.add_argument("--domain-id", type=int, default=None, metavar="ID",
                   help="ROS domain id of the run (default: a free one at random in "
                        f"150-{MAX_DOMAIN_ID})")
    p.add_argument("--executor", choices=("events", "single"), default="events",
                   help="rclpy executor of every process (default events)")
    p.add_argument("--robot-clock", action=argparse.BooleanOptionalAction, default=True,
                   help="robot nodes follow /clock (use_sim_time; default true)")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar on stderr (default: when stderr is a terminal)")
    p.add_argument("--verbose", "-v", action="store_true",
                   help="say on stderr when the processes started, the graph is up, the trial ended")
    # robots on several hosts (docs/hosts.md)
    p.add_argument("--remote-robots", default=None, metavar="IDS",
                   help="robots run by other hosts (`ei-forage robots --ids IDS`), e.g. 20-38; "
                        "needs --domain-id; discovery then reaches the subnet (or --peers)")
    p.add_argument("--peers", default=None, metavar="HOST,...",
                   help="with --remote-robots: discover exactly these hosts (ROS_STATIC_PEERS) "
                        "instead of the subnet")
    p.add_argument("--join-timeout", type=float, default=120.0, metavar="SECONDS",
                   help="with --remote-robots: how long to wait for the other hosts' robots "
                        "(then exit 2; default 120)")
    p.add_argument("--key-file", default=None, metavar="PATH",
                   help="with --remote-robots: the run's shared key, the same file on every "
                        "host (`ei-forage keygen PATH`; default: $EI_FORAGING_KEY_FILE); "
                        "required unless --insecure")
    p.add_argument("--insecure", action="store_true",
                   help="with --remote-robots: run without a key (nothing authenticated; a "
                        "warning says so)")
    live_options.add_arguments(p)


def validate(args: argparse.Namespace) -> tuple[TrialConfig, int, int, str | None]:
    """The config, P, the robots in the simulator's process and the record path;
    ConfigError for any bad input."""
    cfg = config_from_args(args).check_dense()
    spec = selector_spec(cfg.selector)
    if spec is not None and spec.oracle:
        raise ConfigError(f"selector {cfg.selector} uses information no robot has (the "
                          "simulator's timelines of the other robots): it runs headless only "
                          "(ei-forage sim, sweep), not on the ROS graph")
    remote, peers = _hosts(args, cfg)
    local = cfg.robots - len(remote)
    where = " on this host" if remote else ""
    if args.sim_robots == "auto":
        p = args.processes if args.processes is not None else default_processes(local) if local else 0
        if not (1 if local else 0) <= p <= local:
            raise ConfigError(f"--processes must be between 1 and the number of robots "
                              f"({local}{where}), got {p}")
        k = default_sim_robots(local, p)
    else:
        try:
            k = int(args.sim_robots)
        except ValueError:
            raise ConfigError(f"--sim-robots must be a whole number or auto, got "
                              f"{args.sim_robots!r}") from None
        if not 0 <= k <= local:
            raise ConfigError(f"--sim-robots must be between 0 and the number of robots "
                              f"({local}{where}), got {k}")
        rest = local - k
        p = args.processes if args.processes is not None else default_processes(rest) if rest else 0
        if not (1 if rest else 0) <= p <= rest:
            raise ConfigError(f"--processes must be between {1 if rest else 0} and the robots "
                              f"not in the simulator's process ({rest}), got {p}")
    args._remote, args._peers = remote, peers
    if not 0 < args.dead_timeout <= 3600:
        raise ConfigError(f"--dead-timeout must be in (0, 3600] seconds, got {args.dead_timeout}")
    if not 0 < args.graph_timeout <= 3600:
        raise ConfigError(f"--graph-timeout must be in (0, 3600] seconds, got {args.graph_timeout}")
    if args.domain_id is not None and not 0 <= args.domain_id <= MAX_DOMAIN_ID:
        raise ConfigError(f"--domain-id must be in 0-{MAX_DOMAIN_ID}, got {args.domain_id}")
    if args.domain_id is None:
        try:
            domain_range()  # the range its domain is picked in
        except ValueError as e:
            raise ConfigError(str(e)) from None
    try:
        load_needs(cfg)  # what the selector reads before its trial (ACIM's thresholds)
    except OSError as e:
        raise ConfigError(f"cannot read what selector {cfg.selector} needs: {e.strerror or e}") from None
    live_options.check(args)  # a malformed --foxglove / --view address
    record = None
    if args.record is not None:
        record = str(check_record_path(args.record))
        _refuse_to_replace(record, getattr(args, "force", False))
    if remote:  # last: every other mistake is named first
        from ei_sim.auth import key_for_run

        args._key = key_for_run(args.key_file, args.insecure, "--remote-robots")
    return cfg, p, k, record


def _hosts(args: argparse.Namespace, cfg: TrialConfig) -> tuple[list[int], list[str] | None]:
    """--remote-robots, --peers, --join-timeout checked (ConfigError)."""
    from ei_sim.hosts import check_peers_reachable, parse_ids, parse_peers

    args._key = None
    if args.remote_robots is None:
        if args.peers is not None:
            raise ConfigError("--peers needs --remote-robots (a single-host run discovers "
                              "only this host)")
        for flag, given in (("--key-file", args.key_file is not None), ("--insecure", args.insecure)):
            if given:
                raise ConfigError(f"{flag} needs --remote-robots (a single-host run has no "
                                  "other hosts to authenticate)")
        return [], None
    if args.domain_id is None:
        raise ConfigError("--remote-robots needs --domain-id (the robot hosts are given the same one)")
    if not 0 < args.join_timeout <= 3600:
        raise ConfigError(f"--join-timeout must be in (0, 3600] seconds, got {args.join_timeout}")
    remote = parse_ids(args.remote_robots, "--remote-robots", robots=cfg.robots)
    peers = None
    if args.peers is not None:
        peers = parse_peers(args.peers)
        if 0 <= args.domain_id <= MAX_DOMAIN_ID:
            check_peers_reachable(peers, args.domain_id)
    return remote, peers


def run(args: argparse.Namespace) -> int:
    from ei_sim.cli.usage import fail
    from ei_sim.ros.run_bag import partial_path
    from ei_sim.world.summary import format_summary, to_json

    try:
        cfg, processes, sim_robots, record = validate(args)
    except ConfigError as e:
        return fail(str(e))
    mode = "realtime" if args.realtime else "lockstep"
    if args._remote and args._key is None:
        from ei_sim.cli.robots import INSECURE_WARNING

        print(INSECURE_WARNING, file=sys.stderr, flush=True)
    try:  # bound before any process starts: a port in use is bad input (exit 2)
        live = live_options.open_for_trial(args, cfg)
    except ConfigError as e:
        return fail(str(e))
    try:
        with progress_bar(cfg.ticks, f"launch {cfg.robots} robots", args.progress) as bar:
            last = [0]

            def progress(k: int) -> None:
                bar.update(k - last[0])
                last[0] = k

            result = launch_trial(cfg, args.seed, processes=processes, mode=mode, record=record,
                                  executor=args.executor, domain_id=args.domain_id,
                                  dead_timeout_s=args.dead_timeout,
                                  graph_timeout_s=args.graph_timeout, sim_time=args.robot_clock,
                                  on_progress=progress, verbose=args.verbose,
                                  live=live.server if live else None, recorder=args.recorder,
                                  sim_robots=sim_robots,
                                  **({"remote_robots": args._remote, "peers": args._peers,
                                      "join_timeout_s": args.join_timeout, "key": args._key}
                                    if args._remote else {}))
    except LaunchInterrupted:
        print("ei-forage: interrupted; the run was stopped" +
              (f"; its bag, cut short, is {partial_path(record)} ({record} is left as it was)"
               if record else ""), file=sys.stderr)
        return 130
    except JoinTimeout as e:
        print(f"ei-forage: error: {e}", file=sys.stderr)
        return 2
    except LaunchError as e:
        print(f"ei-forage: error: {e}", file=sys.stderr)
        return 1
    finally:
        if live is not None:
            live.close()
            print(live.report(), file=sys.stderr)
    if result.dead:
        print(f"ei-forage: warning: robots declared dead (unresponsive): {result.dead}",
              file=sys.stderr)
    if result.dropped:
        print("ei-forage: warning: malformed messages dropped (not applied): "
              + ", ".join(f"{t} {n}" for t, n in sorted(result.dropped.items())), file=sys.stderr)
    if args.json:
        print(to_json(result.summary))
    else:
        print(format_summary(result.summary))
        extra = f", late commands dropped: {result.late_commands}" if mode == "realtime" else ""
        print(f"  ROS 2 graph: {mode}, {_placement(cfg.robots, processes, sim_robots, args._remote)}, "
              f"{result.wall_s:.2f} s wall "
              f"({result.real_time_factor:.1f}x real time){extra}"
              + (f"\n  recorded to {record}" if record else ""))
    if result.recording_incomplete:
        print(f"ei-forage: warning: recording incomplete: {partial_path(record)} holds the run "
              "up to the recorder's death (read it as a truncated bag); exit status 3",
              file=sys.stderr)
        return EXIT_RECORDING_INCOMPLETE
    return 0


def _placement(robots: int, processes: int, sim_robots: int, remote) -> str:
    """Where the trial's robots ran, in words: '5 robots: 3 in the simulator's process,
    2 in 1 robot process'."""
    def n(k: int, one: str, many: str) -> str:
        return f"{k} {one if k == 1 else many}"

    remote_n = len(remote) if remote else 0
    parts = [f"{sim_robots} in the simulator's process"]
    in_containers = robots - sim_robots - remote_n
    if processes or in_containers:
        parts.append(f"{in_containers} in {n(processes, 'robot process', 'robot processes')}")
    if remote_n:
        parts.append(f"{remote_n} on other hosts")
    return f"{n(robots, 'robot', 'robots')}: " + ", ".join(parts)


def _refuse_to_replace(record: str, force: bool) -> None:
    """A finished bag is never replaced by accident (docs/researcher.md): an existing
    regular file of the recording's name is refused unless ``--force``.  A device
    (/dev/null) is written in place, as before."""
    import os
    import stat

    try:
        st = os.stat(record)
    except OSError:
        return
    if stat.S_ISREG(st.st_mode) and st.st_size > 0 and not force:
        raise ConfigError(f"--record {record!r}: the file exists (a finished bag is never "
                          "replaced by accident); give another name, or --force to replace it")


#: the trial ran to its end and its summary was printed, but the recorder died during it
EXIT_RECORDING_INCOMPLETE = 3
