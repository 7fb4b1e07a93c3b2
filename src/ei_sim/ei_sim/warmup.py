"""Compile every numba kernel a user can reach, once, into the on-disk cache
(:mod:`ei_coordination.kernel_cache`): ``python -m ei_sim.warmup``, which
``make`` runs at the end of the install (issue 32, item 9).

Which kernels a run compiles depends on the path it takes: the headless runner's
one-pass loop (``sim``, sweeps, ``acim-train``), the dense observation and the batch
step of the ROS graph (``launch``, ``demo``: the simulator node senses for all robots at
once, each robot node steps a batch of one), the neighbour grid and several homes (a
world at a density), the solver world's bodies, the fuel paths of the cost scenarios and
the selectors' own kernels, and the game's anonymous matching.  A newcomer's first
commands compiled them one path at a time, about four minutes in all; here they compile in
one process, each once: a short trial of every world on each path, with every selector
family and cost scenario.  Core code: no rclpy, so it runs where the ROS graph does not.

On two cores or more the two paths compile at once (``--jobs``, by default 2 where the
machine has them): a child process compiles the headless loop of every trial, this one
the dense path of every trial and the game's matching, each into the same on-disk cache;
then this process runs every trial once more, which loads what both compiled and
compiles whatever they did not leave there.  The split is by path, not by trial: halves
of the trials compile nearly the same kernels twice (the seventh session measured it),
the two paths share only the small functions both inline.  Numba's cache index is a
file per function that a writer reads, extends and replaces, so two processes saving two
signatures of one function at once can keep only one; the last pass is what makes the
cache whole whatever the interleaving, and its count of compiled functions says what it
found missing (docs/benchmarks.md, "The kernels' warm-up on two cores").
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

from ei_coordination.config import TrialConfig, at_density, world_config

#: (world, robots, selector, cost, density): the paths and shapes a user can reach
TRIALS = (
    ("teambots", 5, "ei", "known", None),
    ("teambots", 5, "ei", "none", None),
    ("teambots", 5, "ei", "none", "paper"),
    ("teambots", 5, "acim", "unknown", None),
    ("teambots", 5, "aei", "none", None),
    ("teambots", 5, "rnd", "none", None),
    ("teambots", 100, "ei", "known", "paper"),
    ("teambots", 100, "ei", "none", "paper"),
    ("resolved", 5, "ei", "none", None),
    ("centre", 5, "acim", "none", None),
    ("direct", 5, "ei", "known", None),
    ("direct", 5, "ei", "none", None),
    ("solver", 5, "ei", "known", None),
    ("solver", 5, "ei", "none", None),
    ("solver", 100, "ei", "none", "paper"),
)
#: the headless loop's neighbour-grid variant, which numba compiles apart from the
#: all-pairs scans: an arena more than ``grid.GRID_MIN_CELLS`` cells a side (about 600
#: robots at the paper's density, the README's 10,000 included); headless only, the dense
#: observation has no grid
GRID_TRIALS = (("teambots", 1000, "ei", "none", "paper"),)
TICKS = 20


def _config(world: str, robots: int, selector: str, cost: str, density: str | None) -> TrialConfig:
    from dataclasses import replace

    from ei_coordination.config import parse_density

    cfg = world_config(world, TrialConfig(robots=robots, selector=selector))
    cfg = replace(cfg, cost=replace(cfg.cost, scenario=cost))
    cfg = replace(cfg, duration_s=TICKS * cfg.world.dt, checkpoints_s=(TICKS * cfg.world.dt,))
    return at_density(cfg, parse_density(density)) if density else cfg.validate()


def _headless(cfg: TrialConfig) -> None:
    from ei_coordination.selectors import load_needs

    from ei_sim.world.runner import run_trial

    run_trial(cfg, 0, thresholds=load_needs(cfg))


def _dense(cfg: TrialConfig) -> None:
    """The ROS graph's path without ROS: the simulator's dense observation of every robot
    and the controller's batch step (a robot node runs it on a batch of one)."""
    from ei_coordination.selectors import load_needs

    from ei_sim.world.runner import build

    import numpy as np

    from ei_coordination.controller import Controller, RobotBatch
    from ei_msgs_py import codecs
    from ei_msgs_py.records import Command

    needs = load_needs(cfg)
    world, sensors, ctrl, batch = build(cfg, 0, needs)
    # a robot node: its observation message decoded into values, stepped as a batch of one
    node_ctrl = Controller(cfg)
    node_batch = RobotBatch.create(cfg, [0], [np.random.default_rng(12345)], needs)
    node_out = Command.zeros(1)
    for _ in range(TICKS):
        obs = sensors.observe(world)
        d, k, l = codecs.observation_values(codecs.encode_observations(obs, rows=[0])[0])
        codecs.encode_command(node_ctrl.step_values(d, k, l, node_batch, node_out)[0], 0, 0, "warm_up")
        cmd, _closed = ctrl.step(obs, batch)
        world.step(cmd)
    obs = sensors.observe(world)
    ctrl.finish(obs.tick, obs.fuel, batch)
    node_ctrl.finish(obs.tick, obs.fuel[:1], node_batch)


def _matching() -> None:
    """``ei-forage game``'s anonymous matching, both designs (one population for a
    symmetric game, two for any other)."""
    import numpy as np

    from ei_sim.experiments.game import matching
    from ei_sim.experiments.game.matrix import MatrixGame

    params = matching.MatchingParams(population=4, rounds=TICKS)
    symmetric = np.array([[0.0, 1.0], [2.0, 0.5]])
    matching.run_matching(MatrixGame(symmetric, symmetric.T), params, mode="one")
    matching.run_matching(MatrixGame(symmetric, -symmetric), params, mode="two")


#: the paths one process of the warm-up compiles (``--part``)
PARTS = ("headless", "dense")


def warm(out=sys.stderr, parts=PARTS) -> float:
    """Compile (or load) every kernel of ``parts`` (the game's matching goes with the
    dense path, which balances the two); the seconds it took."""
    t0 = time.perf_counter()
    if "dense" in parts:
        _matching()
        print(f"  the game's matching: {time.perf_counter() - t0:.0f} s", file=out, flush=True)
    for row in TRIALS + GRID_TRIALS:
        world, robots, selector, cost, density = row
        cfg = _config(*row)
        if "headless" in parts:
            _headless(cfg)
        if "dense" in parts and row in TRIALS:
            _dense(cfg)
        print(f"  {'+'.join(parts)}: {world}, {robots} robots, {selector}, cost {cost}"
              f"{f', density {density}' if density else ''}: {time.perf_counter() - t0:.0f} s",
              file=out, flush=True)
    return time.perf_counter() - t0


def _counting() -> list:
    """numba's compile events, as they start, in this process."""
    from numba.core import event

    compiled = []

    class _Count(event.Listener):
        def on_start(self, e):
            compiled.append(e)

        def on_end(self, e):
            pass

    event.register("numba:compile", _Count())
    return compiled


def _parser():
    import argparse

    from ei_sim.cli.usage import Parser

    p = Parser(prog="python -m ei_sim.warmup", description=__doc__.split("\n\n")[0])
    p.add_argument("--jobs", type=int, choices=(1, 2), default=2 if (os.cpu_count() or 1) > 1 else 1,
                   help="processes that compile at once (default: 2 on a machine of two cores or more)")
    p.add_argument("--part", choices=PARTS, help=argparse.SUPPRESS)  # the child's half
    return p


def main(argv=None) -> int:
    from ei_sim.cli.usage import UsageError, fail

    try:
        args = _parser().parse_args(argv)
    except UsageError as e:
        return fail(str(e))
    compiled = _counting()
    t0 = time.perf_counter()
    if args.part:  # the child of a --jobs 2 warm-up: its path, its count on stdout
        warm(parts=(args.part,))
        print(len(compiled))
        return 0
    child, theirs = None, 0
    if args.jobs == 2:
        child = subprocess.Popen([sys.executable, "-m", "ei_sim.warmup", "--part", "headless"],
                                 stdout=subprocess.PIPE, text=True)
        try:
            warm(parts=("dense",))
        except BaseException:
            child.kill()
            child.wait()
            raise
        out, _ = child.communicate()
        if child.returncode != 0:
            print(f"ei-forage: the warm-up's headless part failed (exit {child.returncode})",
                  file=sys.stderr)
            return 1
        theirs = int(out.split()[-1])
    before = len(compiled)
    warm()  # every path once more: loads what the parts compiled, compiles what they left out
    last = len(compiled) - before
    split = (f"; {theirs} in the headless part, {before} in the dense part, {last} in the "
             "last pass" if child is not None else "")
    print(f"ei-forage: every kernel is in the cache ({theirs + len(compiled)} functions "
          f"compiled{split}, {time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
