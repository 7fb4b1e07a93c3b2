"""A robot container: several robot nodes in one process, on one executor.

What a ROS 2 component container does for C++ nodes, for our rclpy robot nodes: the
launcher spreads N robots over P of these processes (``ei-forage launch --processes
P``).  Each process has one context, one executor (EventsExecutor by default, see
:mod:`ei_sim.ros.graph`) and its share of the robots, all created with
``start_parameter_services=False, enable_rosout=False``.  The nodes stay separate
nodes with their own topics: a container shares an executor, never data.

Why several nodes per process rather than one process per robot: 39 Python processes
would each pay the interpreter, rclpy, numpy and a DDS participant (memory, discovery
traffic, start-up seconds) on a 2-core machine; why more than one process: the GIL
caps one process at one core.  Two processes (plus the simulator) use both cores.

Shutdown: SIGINT/SIGTERM set a flag (:class:`ei_coordination.ros.robot_node.StopFlag`), the spin loop
ends between two callbacks, then the nodes and the context are torn down in that order
(never a callback against a dead context).  The process also asks the kernel for SIGTERM
when its parent dies (no orphans), and checks its parent pid every spin.

Usage (the launcher builds this command line)::

    python -m ei_sim.ros.container --ids 0,2,4 --config '<trial config JSON>' --seed 7
"""

from __future__ import annotations

import argparse
import os
import sys

__all__ = ["main", "parse_ids"]


def parse_ids(text: str) -> list[int]:
    """``0,1,5`` or ``0-4`` or a mix, e.g. ``0-2,7``."""
    out: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        if "-" in part:
            a, b = part.split("-", 1)
            out.extend(range(int(a), int(b) + 1))
        else:
            out.append(int(part))
    return out


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="robot_container", description=__doc__.splitlines()[0])
    p.add_argument("--ids", required=True, help="robot ids hosted here, e.g. 0-4 or 0,2,4")
    p.add_argument("--config", required=True, help="the trial config as JSON (config_json)")
    p.add_argument("--seed", type=int, required=True)
    p.add_argument("--run-token", type=int, default=0, help="the run's token (the launcher's)")
    p.add_argument("--executor", default="events", choices=("events", "single"))
    p.add_argument("--sim-time", action=argparse.BooleanOptionalAction, default=True,
                   help="robot nodes use /clock (use_sim_time, default true)")
    p.add_argument("--parent-pid", type=int, default=None,
                   help="exit when this process is no longer the parent")
    return p


def main(argv: list[str] | None = None) -> int:
    from ei_ros.process import set_parent_death_signal

    set_parent_death_signal()
    args = _parser().parse_args(argv)
    if args.parent_pid is not None and os.getppid() != args.parent_pid:
        return 1  # the launcher is already gone

    from rclpy.parameter import Parameter

    from ei_coordination.config import ConfigError
    from ei_ros.process import RosProcess, share_sim_clock
    from ei_coordination.ros.robot_node import RobotNode

    with RosProcess("robot_container", args=[], executor=args.executor) as proc:
        params = [Parameter("config", value=args.config), Parameter("seed", value=args.seed),
                  Parameter("run_token", value=args.run_token),
                  Parameter("use_sim_time", value=bool(args.sim_time))]
        try:
            for i in parse_ids(args.ids):
                proc.add(RobotNode(i, parameter_overrides=params, context=proc.context))
        except ConfigError as e:
            print(f"robot_container: error: {e}", file=sys.stderr)
            return 2
        share_sim_clock(proc.nodes)  # one /clock subscription for the container
        proc.spin(lambda: args.parent_pid is not None and os.getppid() != args.parent_pid, step=0.25)
        return 0


if __name__ == "__main__":
    raise SystemExit(main())
