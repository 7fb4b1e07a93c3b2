"""Test bags without ROS: a headless trial encoded with the project's codecs.

Why this exists: the replay/report tests need bags whose content is known exactly
(the summary of the very trial that produced them), cheaply and without a ROS graph.
This runs the headless runner's loop (``ei_sim.world.runner.build`` + the controller) and
writes, tick by tick, the messages the ROS graph publishes on the same topics, with the
same types, QoS metadata and codecs, in the order the simulator and robots emit them:

* tick k (k = 0 .. ticks-1): each robot's observation, ``/clock`` (k x dt),
  ``/world/robots`` and ``/world/pucks`` (the state the observations of tick k see,
  i.e. after the step of tick k-1), ``/world/markers`` every ``marker_every`` ticks,
  then each robot's command stamped k x dt and a telemetry message for the events it
  closed at tick k;
* tick ``ticks`` (the end): the final observations (final flag), clock, poses and
  markers, each robot's final telemetry (the events ``Controller.finish`` closes),
  then the latched ``/trial/summary`` (the summary JSON, as ``sim_node`` publishes it).

As the project's recorder does, log times are the sim time of each message's tick
(messages of one tick share it; file order is the order above) and the run's config
and seed go into the rosbag2 ``custom_data`` (``ei.config``, ``ei.seed``).  Bags recorded by the project's own recorder are tested separately
(``tests/test_report.py``, ``tests/test_replay.py``); this module only stands in for
the recorder where a test needs a bag it controls (damage, size, speed).
"""

from __future__ import annotations

import json
import os
from dataclasses import replace
from pathlib import Path

from ei_coordination.config import TrialConfig, world_config, to_mapping
from ei_msgs_py import codecs, topics
from ei_msgs_py.bag import BagWriter
from ei_msgs_py.qos import to_bag_yaml

__all__ = ["make_bag", "small_config", "cut_bag", "recorded_bag", "free_domain"]


def small_config(robots: int = 3, duration_s: float = 20.0, selector: str = "ei",
                 cost: str = "known") -> TrialConfig:
    """A short trial whose bag has deliveries, conflicts and fuel use in a few seconds: in
    the direct world, whose robots meet conflicts at once (the forage world's few robots
    steer round each other for minutes without one)."""
    cfg = world_config("direct")
    cfg = replace(cfg, robots=robots, duration_s=duration_s, selector=selector,
                  checkpoints_s=(duration_s / 2, duration_s),
                  cost=replace(cfg.cost, scenario=cost))
    return cfg.validate()


def make_bag(path: str | os.PathLike[str], cfg: TrialConfig, seed: int = 0, *,
             marker_every: int = 5, chunk_size: int = 64 * 1024,
             summary_message: bool = True, summary_override: dict | None = None,
             compression: str = "none") -> dict:
    """Write the bag of the headless trial (cfg, seed) to ``path``; return its summary.

    The returned summary is the headless runner's own (``summarize`` over the world's
    deliveries and the controller's events), i.e. what ``ei-forage sim --json`` prints.
    ``summary_override`` alters the published ``/trial/summary`` only (a bag whose
    summary message disagrees with its per-tick messages).
    """
    from ei_sim.world.runner import build
    from ei_sim.world.summary import summarize

    cfg.validate()
    world, sensors, ctrl, batch = build(cfg, seed)
    n = cfg.robots
    period = codecs.dt_ns(cfg.world.dt)
    specs = topics.run_topics(n, marker_every)
    frames = [topics.robot_frame(i) for i in range(n)]
    events_all = []
    sent = [0] * n
    static = codecs.arena_markers(cfg.world.arena_size, world.home, cfg.world.home_radius)

    custom = {"ei.config": json.dumps(to_mapping(cfg), sort_keys=True), "ei.seed": str(seed)}
    with BagWriter(path, chunk_size=chunk_size, flush_every_s=1.0, flush_every_wall_s=None,
                   custom_data=custom, compression=compression) as bag:
        for s in specs:
            bag.add_topic(s.name, s.type_name, to_bag_yaml(s.qos))

        def world_state(t_ns: int, tick: int, final: bool = False) -> None:
            obs = sensors.observe(world)
            for i, data in enumerate(codecs.encode_observations(obs, final=final)):
                bag.write(topics.observation(i), data, t_ns)
            bag.write(topics.CLOCK, codecs.encode_clock(t_ns), t_ns)
            bag.write(topics.ROBOT_POSES, codecs.encode_pose_array(
                t_ns, topics.FRAME, world.robot_pos, world.robot_theta), t_ns)
            bag.write(topics.PUCK_POSES, codecs.encode_pose_array(
                t_ns, topics.FRAME, world.puck_pos, z=world.puck_state.astype(float)), t_ns)
            if final or tick % marker_every == 0:
                markers = static + codecs.robot_markers(
                    world.robot_pos, world.robot_theta, world.method, world.alive,
                    cfg.world.robot_radius, world.puck_pos,
                    world.puck_state != 2, cfg.world.puck_radius)
                bag.write(topics.MARKERS, codecs.encode_marker_array(markers, t_ns, topics.FRAME),
                          t_ns)
            return obs

        def telemetry(i: int, tick: int, t_ns: int, evs: list, final: bool) -> None:
            sent[i] += len(evs)
            bag.write(topics.telemetry(i), codecs.encode_telemetry(
                i, tick, evs, total=sent[i], selector=cfg.selector, final=final), t_ns)

        for k in range(cfg.ticks):
            t = k * period
            obs = world_state(t, k)
            cmd, closed = ctrl.step(obs, batch)
            for i in range(n):
                bag.write(topics.command(i), codecs.encode_command(cmd, i, t, frames[i]), t)
            by_robot: dict[int, list] = {}
            for e in closed:
                by_robot.setdefault(e.robot, []).append(e)
            for i in sorted(by_robot):
                telemetry(i, k, t, by_robot[i], final=False)
            events_all.extend(closed)
            world.step(cmd)
        t = cfg.ticks * period
        obs = world_state(t, cfg.ticks, final=True)
        last = ctrl.finish(obs.tick, obs.fuel, batch)
        events_all.extend(last)
        for i in range(n):
            telemetry(i, cfg.ticks, t, [e for e in last if e.robot == i], final=True)
        summary = summarize(cfg, seed, [d.tick for d in world.deliveries], events_all,
                            float(world.fuel_spent.sum()), int((~world.alive).sum())).to_dict()
        if summary_message:
            published = {**summary, **(summary_override or {})}
            bag.write(topics.SUMMARY, codecs.encode_string(json.dumps(published, sort_keys=True)),
                      t)
    return summary


def cut_bag(src: str | os.PathLike[str], dst: str | os.PathLike[str],
            fraction: float = 0.5) -> int:
    """Copy the first ``fraction`` of ``src``'s bytes to ``dst``, as a killed recorder
    leaves a file: the footer and summary are gone and the cut falls inside a chunk
    (the cut is moved off any record boundary by one byte).  Returns the cut offset."""
    data = Path(src).read_bytes()
    cut = int(len(data) * fraction) | 1
    Path(dst).write_bytes(data[:cut])
    return cut


# ------------------------------------------------- bags from the project's recorder

_RECORDED: dict[tuple, tuple[Path, dict]] = {}


def free_domain() -> int:
    """A ROS domain id that no participant on this machine uses, in the launcher's range
    (this pytest-xdist worker's slice of it: tests/conftest.py)."""
    from ei_ros.dds import pick_domain_id

    return pick_domain_id()


def recorded_bag(robots: int = 3, duration_s: float = 20.0, seed: int = 1,
                 selector: str = "ei", cost: str = "known") -> tuple[Path, dict]:
    """A bag recorded by the project's own recorder through ``ei-forage launch
    --record``, and the summary that run printed with ``--json``.

    Recorded once per process and parameter set (the replay and report tests share
    it: a launch costs several seconds), in a temporary directory removed at exit.
    Checkpoints at half and all of the duration, so ``delivered_at`` is not null.
    """
    import atexit
    import shutil
    import subprocess
    import sys
    import tempfile

    key = (robots, duration_s, seed, selector, cost)
    if key in _RECORDED:
        return _RECORDED[key]
    tmp = Path(tempfile.mkdtemp(prefix="ei_recorded_"))
    atexit.register(shutil.rmtree, tmp, True)
    bag = tmp / "run.mcap"
    domain = free_domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    cmd = [sys.executable, "-m", "ei_sim.cli.main", "launch", "--robots", str(robots),
           "--duration", str(duration_s), "--seed", str(seed), "--selector", selector,
           "--cost", cost, "--set", f"checkpoints_s=[{duration_s / 2}, {duration_s}]",
           "--record", str(bag), "--json", "--no-progress", "--domain-id", str(domain)]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=180)
    if proc.returncode != 0:
        raise RuntimeError(f"ei-forage launch failed ({proc.returncode}): {proc.stderr[-2000:]}")
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    _RECORDED[key] = (bag, summary)
    return bag, summary
