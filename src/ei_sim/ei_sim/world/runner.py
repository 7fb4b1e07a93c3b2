"""The headless runner: one trial in one process, all robots in one batch.

A trial is a pure function of (config, seed): ``SeedSequence(seed)`` spawns the
world's generator and one per robot; nothing else is random.

Per tick the runner does what the ROS 2 graph does (sense, decide, act) without
materialising the dense all-robot :class:`~ei_msgs_py.records.Observation`: one
compiled loop senses each robot's contacts into a scratch row (``sensing.sense_one``),
hands that row to the controller's ``perceive_one``, the very function the robot node
runs on its decoded message, and computes the command of every robot that does not
begin a conflict (``methods.write_command``; the others get theirs once Python has
chosen their methods, as in ``Controller.step``).  The rows are the dense observation's columns with
the masked ones dropped, in the same order, so both paths compute the same numbers
(``tests/test_determinism.py`` checks the events are identical).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from ei_coordination.config import TrialConfig
from ei_coordination.controller import (
    K_METHOD,
    KERNEL_DRAWS,
    P_CSV,
    P_CSW,
    P_STARTS,
    P_STATE,
    P_TARGET,
    P_V,
    P_W,
    Controller,
    RobotBatch,
    contacts_read,
    near_range2,
    perceive_one,
)
from ei_coordination.methods.core import write_command
from ei_coordination.params import positional
from ei_coordination.rng import robot_generators
from ei_msgs_py.records import Command, ConflictEvent
from numba import njit

from ei_sim.world.models import make_world
from ei_sim.world.grid import Grid, gather, unpack, window, worthwhile
from ei_sim.world.grid import build as build_grid
from ei_sim.world.homes import nearest
from ei_sim.world.sensing import (
    R_COS_HALF_FOV,
    R_SENSE2,
    R_VISION2,
    Sensors,
    cone_window,
    puck_in_view,
    robot_kept,
    sense_one,
    sort_ids,
)
from ei_sim.world.solver import PuckState, World
from ei_sim.world.summary import TrialSummary, summarize

_FREE = int(PuckState.FREE)


@dataclass
class TrialResult:
    summary: TrialSummary
    events: list[ConflictEvent]
    world: World


def build(cfg: TrialConfig, seed: int, thresholds: object | None = None):
    """World, sensors, controller and robot batch of a trial, before its first tick."""
    world_rng, robot_rngs = robot_generators(seed, cfg.robots)
    world = make_world(cfg.robots, cfg.world, cfg.cost, world_rng)
    sensors = Sensors(cfg.world, cfg.robots, world.m)
    ctrl = Controller(cfg)
    batch = RobotBatch.create(cfg, list(range(cfg.robots)), robot_rngs, thresholds)
    return world, sensors, ctrl, batch


@njit(cache=True)
def _sense_and_perceive(tick, pose, signal, puck_pos, puck_state, fuel, carrying, homes, ranges,
                        scratch, memory, params, out, command, grids):
    """Every robot: its contacts (``sense_one``, or what ``sense_one_grid`` finds through
    the neighbour grids when ``grids`` is not None) into the scratch row, ``perceive_one`` on
    that row, and, unless it begins a conflict (Python chooses its method first), its
    command (``methods.write_command``).  Returns the number of robots beginning a
    conflict (their indices are in ``out``'s ``starts``)."""
    vision_range2, cos_half_fov, sense_range2 = ranges[R_VISION2], ranges[R_COS_HALF_FOV], ranges[R_SENSE2]
    puck_offset, robot_offset, robot_signal, robot_ids, ones, home_i = scratch
    records, rand_buf, rand_ptr = memory
    mp = params[K_METHOD][0]
    state, target, v, w, start_idx = out[P_STATE], out[P_TARGET], out[P_V], out[P_W], out[P_STARTS]
    cs_v, cs_w = out[P_CSV], out[P_CSW]
    home_pts = homes[0]
    vision_range, sin_half_fov = math.sqrt(vision_range2), math.sqrt(max(0.0, 1.0 - cos_half_fov * cos_half_fov))
    if grids is not None:  # this tick's positions, once for every robot's queries
        robot_grid, puck_grid, r_xy, p_xy, puck_ids = grids
        r_start, r_items, r_cidx, r_cell, r_nc, r_reach = unpack(robot_grid)
        p_start, p_items, p_cidx, p_cell, p_nc, p_reach = unpack(puck_grid)
        gather(pose, r_items, build_grid(pose, carrying, -1, r_cell, r_nc, r_start, r_items, r_cidx), r_xy)
        gather(puck_pos, p_items, build_grid(puck_pos, puck_state, _FREE, p_cell, p_nc, p_start, p_items,
                                             p_cidx), p_xy)
    read2 = near_range2(params, sense_range2)  # what every robot's controller reads
    n_starts = 0
    for i in range(pose.shape[0]):
        near2, keep = contacts_read(records[i], read2, sense_range2)
        if grids is not None:
            # sensing.sense_one_grid, written out (kept twice on purpose: that one is the
            # reference tests/test_grid.py holds the scan to, this one the fast path; folding
            # them costs the refcounts below): numba counts a reference for every array
            # handed to an inlined function, each call (14 arrays: 0.07 us a robot, a
            # quarter of the grid's sensing at 1,000 robots); tests/test_grid.py holds
            # sense_one_grid to the scan and this loop's trial to the scans' trial
            x, y = pose[i, 0], pose[i, 1]
            hx, hy = math.cos(pose[i, 2]), math.sin(pose[i, 2])
            x0, x1, y0, y1 = cone_window(x, y, hx, hy, vision_range, cos_half_fov, sin_half_fov,
                                         p_cell, p_nc)
            k = 0
            for row in range(y0 * p_nc, y1 * p_nc, p_nc):
                for t in range(p_start[row + x0], p_start[row + x1]):
                    puck_ids[k] = p_items[t]
                    k += puck_in_view(p_xy[t, 0] - x, p_xy[t, 1] - y, hx, hy, vision_range2, cos_half_fov)
            x0, x1, y0, y1 = window(x, y, r_cell, r_nc, r_reach)
            n = 0
            for row in range(y0 * r_nc, y1 * r_nc, r_nc):
                for t in range(r_start[row + x0], r_start[row + x1]):
                    j = r_items[t]
                    robot_ids[n] = j
                    n += robot_kept(i, j, r_xy[t, 0] - x, r_xy[t, 1] - y, sense_range2, near2, keep)
            sort_ids(puck_ids, k)
            sort_ids(robot_ids, n)
            for c in range(k):
                j = puck_ids[c]
                puck_offset[c, 0], puck_offset[c, 1] = puck_pos[j, 0] - x, puck_pos[j, 1] - y
            for c in range(n):
                j = robot_ids[c]
                robot_offset[c, 0], robot_offset[c, 1] = pose[j, 0] - x, pose[j, 1] - y
                robot_signal[c] = signal[j]
        else:
            k, n = sense_one(i, pose, signal, puck_pos, puck_state, vision_range2, cos_half_fov,
                             sense_range2, near2, keep, puck_offset, robot_offset, robot_signal,
                             robot_ids)
        h = nearest(pose[i, 0], pose[i, 1], homes)
        home_i[0], home_i[1] = home_pts[h, 0] - pose[i, 0], home_pts[h, 1] - pose[i, 1]
        if perceive_one(i, tick, pose[i], carrying[i] >= 0, home_i, fuel[i], puck_offset[:k],
                        ones[:k], robot_offset[:n], ones[:n], robot_ids[:n], robot_signal[:n],
                        memory, params, out):
            start_idx[n_starts] = i
            n_starts += 1
        else:
            write_command(i, pose, fuel, state, v, w, cs_v, cs_w, target, records, rand_buf,
                          rand_ptr, mp, command)
    return n_starts


class HeadlessLoop:
    """A trial's sense-decide-act cycle over all robots, one ``tick()`` a control period."""

    def __init__(self, world: World, sensors: Sensors, ctrl: Controller, batch: RobotBatch,
                 grid: bool | None = None):
        """``grid``: sense through neighbour grids (True), or scan all pairs (False);
        by default the grid wherever the arena is more than ``GRID_MIN_CELLS`` cells a side
        (:func:`ei_sim.world.grid.worthwhile`).  Both give the same rows in the same order."""
        self.world, self.ctrl, self.batch = world, ctrl, batch
        self.ranges = sensors.ranges
        n, m = world.n, world.m
        self.scratch = (np.zeros((m, 2)), np.zeros((n, 2)), np.zeros(n),
                        np.zeros(n, dtype=np.int64), np.ones(max(n, m), dtype=np.bool_), np.zeros(2))
        wc = sensors.cfg
        if grid is None:
            grid = worthwhile(wc.arena_size, max(wc.robot_sense_range, wc.vision_range))
        self.grid = bool(grid)
        # the grids packed (one array each), their positions in cell order, and scratch
        # for the pucks' ids; None for the all-pairs scans (numba compiles that case
        # apart, with no grid at all)
        self.grids = None
        if self.grid:
            robots, pucks = Grid(wc.arena_size, wc.robot_sense_range, n), Grid(wc.arena_size, wc.vision_range, m)
            self.grids = (robots.packed(1), pucks.packed(1), robots.xy, pucks.xy,
                          np.zeros(max(m, 1), dtype=np.int64))
        self.command = Command.zeros(n)  # consumed by the world within the tick: reused
        # the kernel's arguments besides the tick: arrays updated in place, so built once
        self._args = positional(
            _sense_and_perceive, 1, pose=world.robot_pose, signal=world.signal,
            puck_pos=world.puck_pos, puck_state=world.puck_state, fuel=world.fuel,
            carrying=world.carrying, homes=world.homes.arrays, ranges=self.ranges, scratch=self.scratch,
            memory=batch.memory, params=ctrl.params, out=batch.perception.arrays,
            command=self.command.arrays, grids=self.grids)

    def tick(self) -> list[ConflictEvent]:
        """One control period; returns the conflict events it closed."""
        w, ctrl, rb, cmd = self.world, self.ctrl, self.batch, self.command
        rb.streams.ensure(KERNEL_DRAWS)
        n_starts = _sense_and_perceive(w.tick, *self._args)
        closed = []
        if n_starts:
            closed = ctrl.handle_events(w.tick, w.robot_pose, w.fuel, rb, n_starts)
            ctrl.command(w.robot_pose, w.fuel, rb, cmd, rb.perception.starts[:n_starts])
        w.step(cmd)
        return closed


def run_trial(cfg: TrialConfig, seed: int, *, thresholds: object | None = None,
              progress: Callable[[int], None] | None = None,
              observe: Callable[[World, RobotBatch], None] | None = None) -> TrialResult:
    """One trial.  ``observe(world, batch)``, if given, is called before the first tick
    and after each one (read-only: it sees the state the next tick starts from)."""
    cfg.validate()
    world, sensors, ctrl, batch = build(cfg, seed, thresholds)
    loop = HeadlessLoop(world, sensors, ctrl, batch)
    events: list[ConflictEvent] = []
    ticks = cfg.ticks
    report_every = max(1, ticks // 100)
    if observe is not None:
        observe(world, batch)
    for k in range(ticks):
        events.extend(loop.tick())
        if observe is not None:
            observe(world, batch)
        if progress is not None and (k + 1) % report_every == 0:
            progress(report_every)
    events.extend(ctrl.finish(world.tick, world.fuel, batch))
    summary = summarize(cfg, seed, [d.tick for d in world.deliveries], events,
                        float(world.fuel_spent.sum()), int((~world.alive).sum()))
    return TrialResult(summary, events, world)
