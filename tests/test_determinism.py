"""A trial is a pure function of (config, seed), and the controller gives the same
result whether the robots run in one batch or each in a batch of one (as ROS nodes do)."""

import json
import subprocess
import sys

from ei_coordination.config import TrialConfig
from ei_coordination.controller import Controller, RobotBatch
from ei_coordination.rng import robot_generator, robot_generators
from ei_msgs_py.records import Command
from ei_sim.world.runner import run_trial
from ei_sim.world.sensing import Sensors
from ei_sim.world.summary import summarize
from ei_sim.world.models import make_world


def sim_json(*args):
    out = subprocess.run([sys.executable, "-m", "ei_sim.cli.main", "sim", "--json", *args],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_same_seed_byte_identical_json_different_seed_differs():
    args = ["--robots", "6", "--duration", "60", "--selector", "ei"]
    a, b = sim_json(*args, "--seed", "3"), sim_json(*args, "--seed", "3")
    c = sim_json(*args, "--seed", "4")
    assert a == b
    assert json.loads(a)["events_digest"] != json.loads(c)["events_digest"]
    assert json.loads(a).keys() >= {"seed", "robots", "selector", "cost", "duration_s",
                                    "pucks_delivered", "delivered_at", "conflicts", "fuel_spent",
                                    "method_uses", "events_digest"}


def run_one_robot_per_batch(cfg: TrialConfig, seed: int, messages: bool = False) -> dict:
    """The headless loop, but every robot has its own controller state (batch of one)
    and its own generator, built exactly as a robot node builds them; with
    ``messages``, each robot also gets its observation as a robot node does, through its
    message (``encode_observations``, ``observation_values``, ``Controller.step_values``
    into one reused command)."""
    from ei_msgs_py import codecs

    world_rng, _ = robot_generators(seed, cfg.robots)
    world = make_world(cfg.robots, cfg.world, cfg.cost, world_rng)
    sensors = Sensors(cfg.world, cfg.robots, world.m)
    ctrl = Controller(cfg)
    batches = [RobotBatch.create(cfg, [i], [robot_generator(seed, i, cfg.robots)])
               for i in range(cfg.robots)]
    out = Command.zeros(1)
    events = []
    for _ in range(cfg.ticks):
        obs = sensors.observe(world)
        parts = []
        msgs = codecs.encode_observations(obs) if messages else None
        for i, rb in enumerate(batches):
            if messages:
                d, k, l = codecs.observation_values(msgs[i])
                cmd, closed = ctrl.step_values(d, k, l, rb, out)
                cmd = Command.concat([cmd])  # a copy: ``out`` is written again
            else:
                cmd, closed = ctrl.step(obs.row(i), rb)
            parts.append(cmd)
            events.extend(closed)
        world.step(Command.concat(parts))
    obs = sensors.observe(world)
    for i, rb in enumerate(batches):
        row = obs.row(i)
        events.extend(ctrl.finish(row.tick, row.fuel, rb))
    return summarize(cfg, seed, [d.tick for d in world.deliveries], events,
                     float(world.fuel_spent.sum()), int((~world.alive).sum()))


def test_batch_of_one_equals_the_whole_batch():
    from dataclasses import replace

    from ei_coordination.config import CostConfig

    for selector, cost in (("ei", "known"), ("aggression", "none"), ("rnd", "unknown")):
        cfg = TrialConfig(robots=5, selector=selector, duration_s=60.0,
                          cost=replace(CostConfig(), scenario=cost))
        whole = run_trial(cfg, 11).summary
        assert whole.conflicts > 0
        assert run_one_robot_per_batch(cfg, 11) == whole
        assert run_one_robot_per_batch(cfg, 11, messages=True) == whole  # as a robot node


def run_dense(cfg: TrialConfig, seed: int) -> dict:
    """The trial through the dense observation: ``Sensors.observe`` (one column per puck
    and per robot, masked) and ``Controller.step`` over the whole batch, the path the
    headless runner's fused loop replaces."""
    world_rng, robot_rngs = robot_generators(seed, cfg.robots)
    world = make_world(cfg.robots, cfg.world, cfg.cost, world_rng)
    sensors = Sensors(cfg.world, cfg.robots, world.m)
    ctrl = Controller(cfg)
    rb = RobotBatch.create(cfg, list(range(cfg.robots)), robot_rngs)
    events = []
    for _ in range(cfg.ticks):
        cmd, closed = ctrl.step(sensors.observe(world), rb)
        events.extend(closed)
        world.step(cmd)
    obs = sensors.observe(world)
    events.extend(ctrl.finish(obs.tick, obs.fuel, rb))
    return summarize(cfg, seed, [d.tick for d in world.deliveries], events,
                     float(world.fuel_spent.sum()), int((~world.alive).sum()))


def test_dense_observation_path_equals_the_headless_loop():
    from dataclasses import replace

    from ei_coordination.config import CostConfig

    for selector, cost in (("ei", "unknown"), ("repel", "none")):
        cfg = TrialConfig(robots=12, selector=selector, duration_s=60.0,
                          cost=replace(CostConfig(), scenario=cost))
        whole = run_trial(cfg, 5).summary
        assert whole.conflicts > 0
        assert run_dense(cfg, 5) == whole
