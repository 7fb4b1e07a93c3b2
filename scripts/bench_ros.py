#!/usr/bin/env python3
"""Benchmark: a lockstep ROS 2 run against the headless run of the same trial.

For each P (robot processes) and K (robots in the simulator's process) it runs ``ei-forage launch`` in lockstep (via
:func:`ei_sim.ros.launch.launch_trial`, the same code path), checks that the summary equals
the headless one, and reports the wall time of the trial (tick 0 to the summary; start-up
and shutdown separately), the real-time factor (simulated seconds per wall second) and
the CPU seconds each process spent during the trial (read from /proc between tick 1 and
the last tick), which is what the wall time would be bounded by on an idle machine.

The machine is shared: every configuration runs ``--repeat`` times and the best wall
time is reported beside the median.

    python scripts/bench_ros.py                       # 39 robots, 120 s, P = 1 2 3
    python scripts/bench_ros.py --robots 39 --duration 120 --processes 2 --record /tmp/b.mcap
    python scripts/bench_ros.py --processes 2 --foxglove   # with and without a live viewer

``--foxglove``: each repeat runs the trial twice, without and then with the Foxglove
WebSocket server (``launch --foxglove``) and a viewer connected before tick 0 (the
client of ``tests/support/foxglove_client.py`` in its own process, subscribed to what the
shipped layout draws, ``--viewer-topics view`` what the built-in view draws, ``all``
every topic), and reports the slowdown.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from ei_coordination.config import TrialConfig, at_density, parse_density
from ei_sim.ros.launch import default_sim_robots, launch_trial
from ei_sim.world.runner import run_trial

TICKS_PER_S = os.sysconf("SC_CLK_TCK")


def _cpu_s(pid: int) -> float:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / TICKS_PER_S
    except (OSError, IndexError):
        return float("nan")


def _children(pid: int) -> list[int]:
    out = []
    for task in Path("/proc").iterdir():
        if not task.name.isdigit():
            continue
        try:
            ppid = int((task / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        if ppid == pid:
            out.append(int(task.name))
    return out


class CpuMeter:
    """CPU seconds of this process and its children between two ticks of the run."""

    def __init__(self, first: int, last: int):
        self.first, self.last = first, last
        self.start: dict[int, float] = {}
        self.end: dict[int, float] = {}
        self.names: dict[int, str] = {}

    def __call__(self, k: int) -> None:
        if k == self.first:
            me = os.getpid()
            for pid in [me] + _children(me):
                self.start[pid] = _cpu_s(pid)
                try:
                    cmd = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
                except OSError:
                    cmd = []
                text = b" ".join(cmd).decode(errors="replace")
                if pid == me:
                    name = "launcher+sim"
                elif "recorder_node" in text:
                    name = "recorder"
                elif "--ids " in text:
                    ids = text.split("--ids ")[1].split()[0].split(",")
                    name = f"robots {ids[0]}-{ids[-1]}"
                else:
                    name = text[:40]
                self.names[pid] = name
        elif k == self.last:
            for pid in self.start:
                self.end[pid] = _cpu_s(pid)

    def report(self) -> dict[str, float]:
        return {self.names[p]: self.end.get(p, float("nan")) - self.start[p] for p in self.start}


# what a viewer subscribes to: Foxglove with the shipped layout, the built-in view, all
VIEWERS = {"layout": "/world/markers,/ei/progress",
           "view": "/world/robots,/world/pucks,/world/markers,/trial/summary", "all": None}


def _start_viewer(cfg, which: str):
    """The live server of ``launch --foxglove`` and a viewer process subscribed to it
    (waited for: connected before tick 0)."""
    import subprocess

    from ei_msgs_py import codecs, topics
    from ei_sim.live.server import LiveServer

    server = LiveServer("127.0.0.1", 0, topics.run_topics(cfg.robots), codecs.dt_ns(cfg.world.dt),
                        ticks=cfg.ticks)
    client = Path(__file__).resolve().parents[1] / "tests" / "support" / "foxglove_client.py"
    cmd = [sys.executable, str(client), server.url, "--until-closed"]
    if VIEWERS[which]:
        cmd += ["--topics", VIEWERS[which]]
    viewer = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
    end = time.monotonic() + 30
    while server.stats()["clients"] < 1 and time.monotonic() < end:
        time.sleep(0.05)
    return server, viewer


def _stop_viewer(server, viewer) -> str:
    import json

    server.close()
    try:
        out, _ = viewer.communicate(timeout=30)
        got = json.loads(out)["messages"]
    except Exception:  # noqa: BLE001 - the benchmark reports it
        viewer.kill()
        got = "?"
    s = server.stats()
    return (f", viewer took {got} of {s['logged']} messages sent"
            + (f", overflowed {s['overflowed']}" if s["overflowed"] else ""))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=39)
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--selector", default="ei")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--processes", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--sim-robots", nargs="+", default=["auto"], metavar="K|auto",
                    help="robot nodes in the simulator's process, as launch --sim-robots "
                         "(several: each is run with each P)")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--executor", default="events", choices=("events", "single"))
    ap.add_argument("--robot-clock", action=argparse.BooleanOptionalAction, default=True)
    ap.add_argument("--record", action="store_true", help="also record a bag (to a temp dir)")
    ap.add_argument("--recorder", choices=("composed", "process"), default="composed",
                    help="with --record: which recorder (as launch --recorder)")
    ap.add_argument("--foxglove", action="store_true",
                    help="each run also with the live server and a viewer connected")
    ap.add_argument("--viewer-topics", default="layout", choices=sorted(VIEWERS),
                    help="what the viewer subscribes to: layout (what Foxglove subscribes to "
                         "with docs/foxglove/layout.json; default), view (what the built-in "
                         "view subscribes to), all (every topic)")
    ap.add_argument("--density", default=None, metavar="paper|ROBOTS_PER_M2",
                    help="size the world for --robots at this density (as launch --density)")
    args = ap.parse_args()

    cfg = TrialConfig(robots=args.robots, selector=args.selector,
                      duration_s=args.duration, checkpoints_s=(args.duration,))
    cfg = at_density(cfg, parse_density(args.density)) if args.density else cfg.validate()
    print(f"trial: {cfg.robots} robots, selector {cfg.selector}, {cfg.duration_s:g} s "
          f"({cfg.ticks} ticks), seed {args.seed}; machine: {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.2f} at start")
    run_trial(replace(cfg, duration_s=1.0), args.seed)  # warm-up: load the compiled kernels
    t = time.perf_counter()
    ref = run_trial(cfg, args.seed).summary
    head_s = time.perf_counter() - t
    print(f"headless: {head_s:.2f} s wall, real-time factor {cfg.duration_s / head_s:.0f}")
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        for p, k in [(p, k) for p in args.processes for k in args.sim_robots]:
            sim_robots = None if k == "auto" else int(k)
            k = default_sim_robots(cfg.robots, p) if sim_robots is None else sim_robots
            p = f"{p} K={k}"  # the label of the layout in every line below
            walls, totals, cpus = [], [], []
            viewed: list[float] = []
            viewed_cpu: list[dict[str, float]] = []
            for r in range(args.repeat):
                # with and without a viewer in turn, in alternating order (the host's
                # load drifts: neither gets all the quiet moments)
                order = [False, True] if r % 2 == 0 else [True, False]
                for live in (order if args.foxglove else [False]):
                    meter = CpuMeter(1, cfg.ticks)
                    bag = str(Path(tmp) / f"bench_{p}_{r}.mcap") if args.record else None
                    server, viewer = _start_viewer(cfg, args.viewer_topics) if live else (None, None)
                    try:
                        res = launch_trial(cfg, args.seed, processes=int(p.split()[0]),
                                           sim_robots=k, record=bag, recorder=args.recorder,
                                           executor=args.executor, sim_time=args.robot_clock,
                                           on_progress=meter, live=server)
                    finally:
                        got = _stop_viewer(server, viewer) if live else ""
                    same = res.summary == ref
                    ok &= same
                    (viewed if live else walls).append(res.wall_s)
                    if live:
                        viewed_cpu.append(meter.report())
                    else:
                        totals.append(res.total_wall_s)
                        cpus.append(meter.report())
                    size = f", bag {Path(bag).stat().st_size / 1e6:.1f} MB" if bag else ""
                    print(f"  P={p} run {r + 1}{' with a viewer' if live else ''}: "
                          f"{res.wall_s:.2f} s trial wall "
                          f"({res.total_wall_s:.2f} s with start-up and shutdown), "
                          f"{res.ticks_per_s:.0f} ticks/s, real-time factor "
                          f"{res.real_time_factor:.1f}, same summary as headless: {same}{size}{got}")
            best = min(walls)
            cpu = cpus[walls.index(best)]
            cpu_text = ", ".join(f"{k} {v:.2f}" for k, v in cpu.items())
            # per tick: N observations out, N commands back (each taken by the simulator
            # and published by a robot), /clock and two pose arrays; telemetry and
            # markers are rarer and left out of the count
            per_tick = 2 * cfg.robots + 3
            msgs = per_tick * (cfg.ticks - 1)
            print(f"P={p}: {per_tick} messages a tick; CPU per message, every process's "
                  f"share summed: {1e6 * sum(cpu.values()) / msgs:.0f} us "
                  f"(the simulator's process alone: {1e6 * cpu.get('launcher+sim', 0.0) / msgs:.0f} us)")
            print(f"P={p}: best {best:.2f} s (median {statistics.median(walls):.2f}), "
                  f"real-time factor {cfg.duration_s / best:.1f} (median "
                  f"{cfg.duration_s / statistics.median(walls):.1f}), "
                  f"{best / head_s:.1f}x the headless wall; CPU s during the trial: {cpu_text} "
                  f"(sum {sum(cpu.values()):.2f})")
            if viewed:
                print(f"P={p} with a viewer ({args.viewer_topics} topics): best {min(viewed):.2f} s "
                      f"(median {statistics.median(viewed):.2f}) against {best:.2f} s "
                      f"(median {statistics.median(walls):.2f}) without: "
                      f"{100 * (min(viewed) / best - 1):+.1f}% best, "
                      f"{100 * (statistics.median(viewed) / statistics.median(walls) - 1):+.1f}% median")
                sim_cpu = [c.get("launcher+sim", float("nan")) for c in cpus]
                sim_cpu_v = [c.get("launcher+sim", float("nan")) for c in viewed_cpu]
                print(f"P={p} CPU s of the launcher+sim process during the trial, median: "
                      f"{statistics.median(sim_cpu_v):.2f} with a viewer, "
                      f"{statistics.median(sim_cpu):.2f} without "
                      f"({100 * (statistics.median(sim_cpu_v) / statistics.median(sim_cpu) - 1):+.1f}%)")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")
    if not ok:
        print("MISMATCH: a ROS run's summary differs from the headless one", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
