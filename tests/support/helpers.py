"""Small builders shared by the core tests: worlds with hand-placed objects and
hand-written observations (batches of one)."""

from __future__ import annotations

import importlib.util
import math
import sys
import time
from dataclasses import replace

import numpy as np

from ei_coordination.config import world_config
from ei_msgs_py.records import Observation
from ei_sim.world.models import make_world
from ei_sim.world.solver import World


def load_script(stem: str, module: str | None = None):
    """The project's ``scripts/<stem>.py`` as a module (registered in ``sys.modules`` under
    ``module``, default ``stem``: its dataclasses look their module up there)."""
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "scripts" / f"{stem}.py"
    spec = importlib.util.spec_from_file_location(module or stem, path)
    loaded = importlib.util.module_from_spec(spec)
    sys.modules[module or stem] = loaded
    spec.loader.exec_module(loaded)
    return loaded


def empty_world(n_robots: int = 1, cost: str = "none", pucks: tuple[int, int] = (0, 0),
                seed: int = 0, world: str = "solver", **world_overrides) -> World:
    """A world of the named profile (default the solver world, which the older tests
    describe) with ``pucks`` = (stationary, moving) pucks."""
    base = world_config(world)
    cfg = replace(base.world, stationary_pucks=pucks[0], moving_pucks=pucks[1], **world_overrides)
    return make_world(n_robots, cfg, replace(base.cost, scenario=cost), np.random.default_rng(seed))


def observation(*, pose=(1.0, 1.0, 0.0), pucks=(), robots=(), carrying=False, fuel=100.0,
                home=(2.5, 2.5), tick=10) -> Observation:
    """Robot 0's observation: ``pucks`` as world offsets (dx, dy); ``robots`` as
    (id, dx, dy, signal)."""
    x, y, th = pose
    k, l = len(pucks), len(robots)
    return Observation(
        tick=tick, robot_id=np.array([0]), pose=np.array([[x, y, th]]),
        velocity=np.zeros((1, 3)), fuel=np.array([fuel]), carrying=np.array([carrying]),
        home=np.array([[home[0] - x, home[1] - y]]),
        puck_offset=np.array(pucks, dtype=float).reshape(1, k, 2),
        puck_mask=np.ones((1, k), dtype=bool),
        robot_offset=np.array([r[1:3] for r in robots], dtype=float).reshape(1, l, 2),
        robot_velocity=np.zeros((1, l, 2)),
        robot_signal=np.array([r[3] for r in robots], dtype=float).reshape(1, l),
        robot_ids=np.array([r[0] for r in robots], dtype=np.int64).reshape(1, l),
        robot_mask=np.ones((1, l), dtype=bool))


def polar(r: float, deg: float) -> tuple[float, float]:
    return (r * math.cos(math.radians(deg)), r * math.sin(math.radians(deg)))


def headless_json(trial, timeout: float = 120) -> str:
    """``ei-forage sim <trial> --json``'s stdout: the summary every ROS 2 or multi-host
    run of the same trial must equal, byte for byte (a failing run fails the test with
    its stderr)."""
    import subprocess

    r = subprocess.run([sys.executable, "-m", "ei_sim.cli.main", "sim", *trial, "--json"],
                       capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, r.stderr
    return r.stdout


def wait_for(pred, timeout: float, what: str, step: float = 0.05):
    """``pred()``'s first truthy value, polled every ``step`` seconds; AssertionError
    naming ``what`` after ``timeout`` seconds."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = pred()
        if value:
            return value
        time.sleep(step)
    raise AssertionError(f"timed out waiting for {what}")


def host_drops_line(host_err: str) -> str:
    """A robot host's warning line of what it dropped (``ei-forage robots`` stderr)."""
    line = next((line for line in host_err.splitlines() if "dropped (not applied)" in line), None)
    assert line is not None, host_err
    return line
