#!/usr/bin/env python3
"""Benchmark: wall time of a headless trial against the bare pymunk physics.

Prints, for a 39-robot, 20-minute trial (12,000 ticks at 10 Hz):
  * the trial's wall time (sensing, controllers, world, physics), after a warm-up trial
    so numba's compiled kernels are loaded from its cache; the timed trials run exactly
    as ``ei-forage sim`` runs them, with nothing wrapped;
  * the time a further trial spent inside ``pymunk.Space.step`` (timed by wrapping it);
  * the bare physics, replayed: the same world, freshly built with the same seed,
    stepped the same number of times with no sensing and no controllers, each tick
    handed the body velocities the trial sent (one ``pymunk.batch`` call).  The robots
    retrace the trial's paths to within about a millimetre (the script prints the
    drift: parking grasped pucks reorders pymunk's broad phase in the trial), so the
    physics has the same joints and contacts to solve;
  * the bare physics at rest: the fresh world stepped with no commands at all (the
    robots stand still and never touch);
and the ratios.  The trial, the replay and the rest are timed in alternating rounds
(``--repeat``, default 5), so that each sees the same machine; the best of each is
reported, and the trial/replay ratio of every round too.

``--world teambots`` (the default) and ``--world solver`` pick the world.  In the
TeamBots world the physics is more than pymunk: the robots' motion and their contacts
(TeamBots' cancel-the-move rule) are the world's own compiled kernel, and pymunk moves
the pucks.  Its replayed baseline is therefore the world itself, ``World.step``,
handed each tick the commands the trial sent (no sensing, no controllers); the script
also prints pymunk alone replaying the trial's body velocities, the stricter floor.
Run: ``.venv/bin/python scripts/bench_headless.py [--robots N] [--world NAME]``.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np
import pymunk.batch as pbatch

from ei_coordination.config import TrialConfig, world_config
from ei_msgs_py.records import Command
from ei_sim.world import runner
from ei_sim.world import solver as world_mod


def instrumented_trial(cfg: TrialConfig, seed: int, record: list[bytes], commands: list[tuple]):
    """(time inside Space.step, result) of a trial whose world is wrapped; ``record``
    gets each tick's velocity buffer, ``commands`` each tick's command arrays."""
    inside = [0.0]

    def build(cfg_, seed_, thresholds=None, _orig=runner.build):
        world, sensors, ctrl, batch = _orig(cfg_, seed_, thresholds)
        space_step = world.space.step

        def step(dt):
            t = time.perf_counter()
            space_step(dt)
            inside[0] += time.perf_counter() - t
        world.space.step = step
        world_step = world.step

        def recording_step(cmd):
            commands.append(tuple(a.copy() for a in cmd.arrays))
            world_step(cmd)
            record.append(world._set_buf.tobytes())  # what this tick sent to pymunk
        world.step = recording_step
        return world, sensors, ctrl, batch

    runner.build, saved = build, runner.build
    try:
        result = runner.run_trial(cfg, seed)
        return inside[0], result
    finally:
        runner.build = saved


def replayed_physics(cfg: TrialConfig, seed: int, sent: list[bytes]):
    """Wall time of stepping a fresh world with the recorded velocities; its final poses."""
    world, *_ = runner.build(cfg, seed)
    space, buf = world.space, pbatch.Buffer()
    h = cfg.world.dt / cfg.world.physics_substeps
    t0 = time.perf_counter()
    for data in sent:
        buf.set_float_buf(data)
        pbatch.set_space_bodies(space, world_mod._FIELDS_SET, buf)
        for _ in range(cfg.world.physics_substeps):
            space.step(h)
    wall = time.perf_counter() - t0
    world._read_state()
    return wall, world.robot_pose.copy()


def replayed_world(cfg: TrialConfig, seed: int, commands: list[tuple]):
    """Wall time of a fresh world stepped (``World.step``) with the recorded commands;
    its final poses."""
    world, *_ = runner.build(cfg, seed)
    cmd = Command.zeros(cfg.robots)
    t0 = time.perf_counter()
    for arrays in commands:
        for dst, src in zip(cmd.arrays, arrays):
            dst[:] = src
        world.step(cmd)
    wall = time.perf_counter() - t0
    return wall, world.robot_pose.copy()


def at_rest(cfg: TrialConfig, seed: int) -> float:
    """Wall time of stepping a fresh world with no commands at all."""
    world, *_ = runner.build(cfg, seed)
    t0 = time.perf_counter()
    for _ in range(cfg.ticks):
        world.space.step(cfg.world.dt)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robots", type=int, default=39)
    ap.add_argument("--duration", type=float, default=1200.0)
    ap.add_argument("--selector", default="ei")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=5,
                    help="rounds of (trial, replay, rest) timed; the best of each is reported")
    ap.add_argument("--world", default="teambots", help="named world (default teambots)")
    args = ap.parse_args()
    cfg = replace(world_config(args.world), robots=args.robots, selector=args.selector,
                  duration_s=args.duration)
    teambots = cfg.world.model == "teambots"
    runner.run_trial(replace(cfg, duration_s=10.0), args.seed)  # warm-up: load compiled kernels

    sent: list[bytes] = []
    commands: list[tuple] = []
    inside, recorded = instrumented_trial(cfg, args.seed, sent, commands)

    # the three timings alternate, round by round, so that each sees the same machine
    # (this host is shared: a run of one alone can be 10-30% off a run of another)
    trials, replays, rests, pymunks = [], [], [], []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        result = runner.run_trial(cfg, args.seed)
        trials.append(time.perf_counter() - t0)
        assert result.summary == recorded.summary
        wall, final = replayed_physics(cfg, args.seed, sent)
        pymunks.append(wall)
        if teambots:
            wall, final = replayed_world(cfg, args.seed, commands)
        replays.append(wall)
        rests.append(at_rest(cfg, args.seed))
    drift = float(np.abs(final - recorded.world.robot_pose).max())
    best_trial, best_replay, best_rest = min(trials), min(replays), min(rests)
    paired = sorted(t / r for t, r in zip(trials, replays))

    s = result.summary
    print(f"trial: {args.robots} robots, {args.world} world, {args.duration:g} s simulated "
          f"({cfg.ticks} ticks), selector {args.selector}, seed {args.seed}: "
          f"{s.pucks_delivered} pucks, {s.conflicts} conflicts")
    print(f"  trial wall time (best of {args.repeat}):       {best_trial:7.3f} s")
    print(f"  pymunk Space.step inside a trial:    {inside:7.3f} s")
    what = "the world replaying the commands" if teambots else "bare physics, replayed commands"
    print(f"  {what + ':':<36} {best_replay:7.3f} s   "
          f"(robots end {drift:.1e} m from the trial's poses)")
    if teambots:
        print(f"  pymunk alone, replayed velocities:   {min(pymunks):7.3f} s")
    print(f"  bare physics, robots at rest:        {best_rest:7.3f} s")
    print(f"  trial / {'world' if teambots else 'bare physics'}, replayed:"
          f"{'':<{6 if teambots else 0}}      {best_trial / best_replay:7.2f} x   "
          f"(round by round: {' '.join(f'{x:.2f}' for x in paired)})")
    if teambots:
        print(f"  trial / pymunk alone, replayed:      {best_trial / min(pymunks):7.2f} x")
    print(f"  trial / physics inside the trial:    {best_trial / inside:7.2f} x")
    print(f"  trial / bare physics at rest:        {best_trial / best_rest:7.2f} x")
    print(f"  real-time factor:                    {args.duration / best_trial:7.0f}")


if __name__ == "__main__":
    main()
