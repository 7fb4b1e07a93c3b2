"""The headless runner: one trial in one process, all robots in one batch.

A trial is a pure function of (config, seed): ``SeedSequence(seed)`` spawns the
world's generator and one per robot; nothing else is random.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from ei_coordination.config import TrialConfig
from ei_coordination.controller import Controller, RobotBatch
from ei_coordination.rng import robot_generators
from ei_msgs_py.records import ConflictEvent

from .sensing import Sensors
from .summary import summarize
from .world import World


@dataclass
class TrialResult:
    summary: dict
    events: list[ConflictEvent]
    world: World


def build(cfg: TrialConfig, seed: int, thresholds: object | None = None):
    """World, sensors, controller and robot batch of a trial, before its first tick."""
    world_rng, robot_rngs = robot_generators(seed, cfg.robots)
    world = World(cfg.robots, cfg.world, cfg.cost, world_rng)
    sensors = Sensors(cfg.world, cfg.robots, world.m)
    ctrl = Controller(cfg)
    batch = RobotBatch.create(cfg, list(range(cfg.robots)), robot_rngs, thresholds)
    return world, sensors, ctrl, batch


def run_trial(cfg: TrialConfig, seed: int, *, thresholds: object | None = None,
              progress: Callable[[int], None] | None = None) -> TrialResult:
    cfg.validate()
    world, sensors, ctrl, batch = build(cfg, seed, thresholds)
    events: list[ConflictEvent] = []
    ticks = cfg.ticks
    report_every = max(1, ticks // 100)
    for k in range(ticks):
        cmd, closed = ctrl.step(sensors.observe(world), batch)
        events.extend(closed)
        world.step(cmd)
        if progress is not None and (k + 1) % report_every == 0:
            progress(report_every)
    events.extend(ctrl.finish(sensors.observe(world), batch))
    summary = summarize(cfg, seed, [d.tick for d in world.deliveries], events,
                        float(world.fuel_spent.sum()), int((~world.alive).sum()))
    return TrialResult(summary, events, world)
