"""Worlds of any size at the paper's density (issue 16): ``--density`` sizes the arena,
the pucks and the homes; several homes, each robot's nearest one; bad input refused."""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from ei_coordination.config import DENSITIES, TrialConfig, at_density
from ei_sim.world.homes import Homes, nearest

PAPER = DENSITIES["paper"]


def sim(*args):
    out = subprocess.run([sys.executable, "-m", "ei_sim.cli.main", "sim", *args],
                         capture_output=True, text=True, timeout=300)
    return out.returncode, out.stdout, out.stderr


def test_the_paper_density_at_39_robots_is_the_paper_world():
    base = replace(TrialConfig(), robots=39)
    assert at_density(base, PAPER) == base.validate()
    args = ["--robots", "39", "--duration", "60", "--seed", "4", "--json"]
    a, b = sim(*args), sim(*args, "--density", "paper")
    assert a[0] == b[0] == 0 and a[1] == b[1]


@pytest.mark.parametrize("n", [100, 1000, 10000])
def test_a_world_at_the_paper_density(n):
    cfg = at_density(replace(TrialConfig(), robots=n), PAPER)
    w = cfg.world
    assert math.isclose(n / w.arena_size ** 2, 39 / 25)  # robots per m^2
    assert w.stationary_pucks + w.moving_pucks == round(40 * n / 39)
    assert abs(w.stationary_pucks - w.moving_pucks) <= 1
    homes = w.homes()
    tiles = round(w.arena_size / 5.0)
    assert len(homes) == tiles * tiles
    side = w.arena_size / tiles  # each tile's home where the paper's is in its arena
    for k, (x, y) in enumerate(homes):
        assert math.isclose(x % side, 0.12 * side, abs_tol=1e-9)
        assert math.isclose(y % side, 0.12 * side, abs_tol=1e-9)


def test_nearest_home_is_the_brute_force_nearest():
    rng = np.random.default_rng(3)
    for h in (1, 2, 7, 50, 256):
        pts = rng.uniform(0, 40, (h, 2))
        pts[h // 2:] = np.round(pts[h // 2:])  # some on cell lines, some ties
        homes = Homes([tuple(p) for p in pts], 40.0)
        for x, y in np.vstack([rng.uniform(-2, 42, (300, 2)), np.round(rng.uniform(0, 40, (50, 2)))]):
            d2 = (pts[:, 0] - x) ** 2 + (pts[:, 1] - y) ** 2
            assert nearest(x, y, homes.arrays) == int(np.flatnonzero(d2 == d2.min())[0])


def test_a_thousand_robots_deliver_at_several_homes():
    from ei_sim.world.runner import HeadlessLoop, build

    cfg = replace(at_density(replace(TrialConfig(), robots=1000, selector="repel"), PAPER),
                  duration_s=120.0, checkpoints_s=(120.0,)).validate()
    world, sensors, ctrl, batch = build(cfg, 2)
    loop = HeadlessLoop(world, sensors, ctrl, batch)
    assert loop.grid and world.neighbour_grid
    where = set()
    for _ in range(cfg.ticks):  # (seed 2: about 90 of the 1,200 ticks until it holds)
        before = len(world.deliveries)
        loop.tick()
        for d in world.deliveries[before:]:
            where.add(nearest(world.robot_pose[d.robot, 0], world.robot_pose[d.robot, 1],
                              world.homes.arrays))
        if len(world.deliveries) > 20 and len(where) > 5:
            break
    assert len(world.deliveries) > 20 and len(where) > 5  # many homes in use


def test_the_observation_offers_the_nearest_home():
    from ei_sim.world.runner import build

    cfg = at_density(replace(TrialConfig(), robots=300), PAPER)
    world, sensors, _, _ = build(cfg, 1)
    obs = sensors.observe(world)
    pts = world.homes.points
    for i in range(world.n):
        d = pts - world.robot_pos[i]
        k = int(np.argmin(np.hypot(d[:, 0], d[:, 1])))
        assert np.array_equal(obs.home[i], pts[k] - world.robot_pos[i])


@pytest.mark.parametrize("args,needle", [
    (["--robots", "300", "--density", "80"], "leave no room"),
    (["--robots", "300", "--density", "0"], "a density is 'paper' or a positive number"),
    (["--robots", "300", "--density", "nan"], "a density is 'paper' or a positive number"),
    (["--robots", "300", "--density", "dense"], "a density is 'paper' or a positive number"),
    (["--robots", "300", "--density", "paper", "--set", "world.home_at=[0.5, 0.5]"], "cannot be combined"),
    (["--robots", "5000"], "do not fit"),  # the paper's 5 m arena, no density
    (["--set", "world.robot_sense_range=0"], "robot_sense_range"),  # a zero-size grid cell
    (["--set", "world.vision_range=0"], "vision_range"),
    (["--set", "world.home_at=[0.5, 0.5, 0.5]"], "pairs of fractions"),
])
def test_bad_sizes_are_one_line(args, needle):
    code, out, err = sim(*args, "--duration", "1")
    assert code == 2 and err.count("\n") == 1 and needle in err, err


def test_a_sweep_spec_at_a_density():
    from ei_sim.experiments.spec import SpecError, parse_spec

    text = ('robots = [39, 80]\nselectors = ["repel"]\ncosts = ["none"]\ntrials = 1\n'
            'duration_s = 10\ncheckpoints_s = [10]\ndensity = "paper"\n')
    spec = parse_spec(text)
    sizes = {t.cfg.robots: t.cfg.world.arena_size for t in spec.trials()}
    assert sizes[39] == 5.0 and math.isclose(sizes[80], 5.0 * math.sqrt(80 / 39))
    assert len({t.config_hash for t in spec.trials()}) == 1  # the density is one setting
    assert parse_spec(text.replace('density = "paper"\n', "")).config_hash != spec.config_hash
    with pytest.raises(SpecError, match="cannot be combined"):
        parse_spec(text + "[config]\nworld = { arena_size = 9.0 }\n")
    with pytest.raises(SpecError, match="density is 'paper'"):
        parse_spec(text.replace('"paper"', '"thick"'))
