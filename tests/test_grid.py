"""The neighbour grid gives exactly what all pairs give (issue 16): the same contacts, in
the same order, on random scenes with robots on cell borders and the arena's edges and
ranges larger than a cell; the gripper takes the same puck; and a 1,000-robot trial has
the same events with the grid as with the all-pairs scans (kept as the oracle)."""

from __future__ import annotations

import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from ei_coordination.config import TrialConfig
from ei_sim.world.grid import Grid, build, gather, worthwhile
from ei_sim.world.sensing import sense_one, sense_one_grid
from ei_sim.world.solver import PuckState

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))


def scene(rng, n, m, arena, cell):
    """Random poses, a third of them on cell borders or the arena's edges."""
    pose = np.column_stack([rng.uniform(0, arena, n), rng.uniform(0, arena, n),
                            rng.uniform(-math.pi, math.pi, n)])
    k = n // 3
    lines = np.arange(0.0, arena + cell / 2, cell)
    pose[:k, 0] = rng.choice(np.concatenate([lines, [0.0, arena]]), k)
    pose[k // 2:k, 1] = rng.choice(lines, k - k // 2)
    puck = np.column_stack([rng.uniform(0, arena, m), rng.uniform(0, arena, m)])
    puck[: m // 4, 0] = rng.choice(lines, m // 4)
    state = rng.choice([0, 0, 0, 1, 2], m).astype(np.int64)  # free, carried, delivered
    return pose, puck, state


@pytest.mark.parametrize("seed,cell_scale", [(0, 1.0), (1, 1.0), (2, 0.45), (3, 0.3), (4, 2.0)])
def test_sensing_through_the_grid_equals_all_pairs(seed, cell_scale):
    """cell_scale < 1: the ranges are larger than a cell (a reach of 2-4 cells)."""
    rng = np.random.default_rng(seed)
    arena, sense, vision, n, m = 12.0, 1.0, 1.4, 300, 320
    pose, puck, state = scene(rng, n, m, arena, sense * cell_scale)
    signal = rng.uniform(0, 1, n)
    cos_half = math.cos(math.radians(90.0))
    rgrid, pgrid = Grid(arena, sense * cell_scale, n), Grid(arena, vision * cell_scale, m)
    gather(pose, rgrid.items, build(pose, np.zeros(n, dtype=np.int64), -1, rgrid.cell, rgrid.nc,
                                    *rgrid.arrays), rgrid.xy)
    gather(puck, pgrid.items, build(puck, state, int(PuckState.FREE), pgrid.cell, pgrid.nc,
                                    *pgrid.arrays), pgrid.xy)
    rg = (rgrid.start, rgrid.items, rgrid.xy, rgrid.cell, rgrid.nc, math.ceil(sense / rgrid.cell))
    pg = (pgrid.start, pgrid.items, pgrid.xy, pgrid.cell, pgrid.nc, math.ceil(vision / pgrid.cell))
    seen_any = 0
    for i in range(n):
        a = (np.zeros((m, 2)), np.zeros((n, 2)), np.zeros(n), np.zeros(n, dtype=np.int64))
        b = (np.zeros((m, 2)), np.zeros((n, 2)), np.zeros(n), np.zeros(n, dtype=np.int64))
        ka, na = sense_one(i, pose, signal, puck, state, vision ** 2, cos_half, sense ** 2,
                           sense ** 2, -1, *a)
        kb, nb = sense_one_grid(i, pose, signal, puck, vision ** 2, cos_half, sense ** 2,
                                sense ** 2, -1, rg, pg,
                                *b, np.zeros(m, dtype=np.int64))
        assert (ka, na) == (kb, nb)
        assert np.array_equal(a[0][:ka], b[0][:kb]) and np.array_equal(a[1][:na], b[1][:nb])
        assert np.array_equal(a[2][:na], b[2][:nb]) and np.array_equal(a[3][:na], b[3][:nb])
        seen_any += ka + na
    assert seen_any > n  # the scenes have contacts to compare


def test_a_grid_cell_must_have_a_size():
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="positive size"):
            Grid(5.0, bad, 10)
    assert not worthwhile(8.3, 1.4) and worthwhile(8.5, 1.4)  # 6 cells a side, then 7


def test_the_gripper_takes_the_same_puck_through_the_grid():
    from bench_scale import config_for

    cfg = config_for(1000, replace(TrialConfig(), selector="repel"))
    from ei_sim.world.runner import build as build_trial

    for seed in range(3):
        worlds = [build_trial(cfg, seed)[0] for _ in range(2)]
        worlds[1].set_neighbour_grid(False)
        jitter = np.random.default_rng(seed).normal(0, 0.03, (cfg.robots, 2))
        h = cfg.robots // 2
        for w in worlds:  # every robot asks; half have a puck or two near their gripper point
            grip = w.robot_pose[:h, :2] + w.cfg.robot_radius * np.column_stack(
                [np.cos(w.robot_pose[:h, 2]), np.sin(w.robot_pose[:h, 2])])
            w.puck_pos[:h] = grip + jitter[:h]
            w.puck_pos[h: 2 * h] = grip + jitter[h: 2 * h] / 2
        for w in worlds:
            w._grasp(np.arange(w.n))
        assert worlds[0].neighbour_grid and (worlds[0].carrying >= 0).sum() > 50
        assert np.array_equal(worlds[0].carrying, worlds[1].carrying)
        assert np.array_equal(worlds[0].puck_state, worlds[1].puck_state)


def test_a_thousand_robot_trial_has_the_same_events_with_the_grid_as_with_all_pairs():
    from bench_scale import config_for

    from ei_sim.world.runner import HeadlessLoop
    from ei_sim.world.runner import build as build_trial
    from ei_sim.world.summary import events_digest

    cfg = config_for(1000, replace(TrialConfig(), selector="ei"))
    out = []
    for grid in (True, False):
        world, sensors, ctrl, batch = build_trial(cfg, 11)
        world.set_neighbour_grid(grid)
        loop = HeadlessLoop(world, sensors, ctrl, batch, grid=grid)
        assert loop.grid is grid
        events = []
        for _ in range(300):
            events.extend(loop.tick())
        out.append((events_digest(events), len(events), world.robot_pose.copy(),
                    world.puck_pos.copy(), len(world.deliveries)))
    assert out[0][1] > 200  # conflicts happened
    assert out[0][0] == out[1][0]
    assert np.array_equal(out[0][2], out[1][2]) and np.array_equal(out[0][3], out[1][3])
    assert out[0][4] == out[1][4]


def test_start_poses_are_the_all_pairs_placements():
    """The grid-placed start poses are those of the all-pairs rejection sampling (the
    same draws, the same decisions), here written out as the oracle."""
    from ei_sim.world.runner import build as build_trial

    for n, arena in ((39, 5.0), (300, 14.0)):
        cfg = replace(TrialConfig(), robots=n, world=replace(TrialConfig().world, arena_size=arena)).validate()
        world = build_trial(cfg, 5)[0]
        c = cfg.world
        rng = np.random.default_rng(np.random.SeedSequence(5).spawn(n + 1)[0])
        lo, hi, min_d = c.robot_radius + c.start_clearance, arena - c.robot_radius - c.start_clearance, \
            2 * c.robot_radius + c.start_clearance
        placed = []
        for _ in range(n):
            for _attempt in range(5000):
                p = rng.uniform(lo, hi, 2)
                if all(np.hypot(*(p - q)) >= min_d for q in placed):
                    placed.append(p)
                    break
        assert np.array_equal(np.array(placed), world.robot_pose[:, :2])
