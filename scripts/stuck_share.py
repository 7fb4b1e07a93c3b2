#!/usr/bin/env python3
"""How much of the robots' time is neither coordinating nor moving (a jam no detector saw).

    .venv/bin/python scripts/stuck_share.py [--robots 39] [--selector repel] [--seeds 1000,1001,1002] [--set K=V ...]

Runs headless trials and counts, per tick, the robots that are not in a coordination
method and moved less than a tenth of a full-speed step since the tick before
("stuck"), next to ``coordination_share``.  A reading of docs/calibration.md's Outcome
("the large teams' time goes to the avoid schema's own jams") rests on this measurement.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

import json

from ei_coordination.config import from_mapping, world_config
from ei_sim.world.runner import HeadlessLoop, build


def stuck_share(cfg, seed: int) -> tuple[float, float]:
    world, sensors, ctrl, batch = build(cfg, seed)
    loop = HeadlessLoop(world, sensors, ctrl, batch)
    step = cfg.world.max_speed * cfg.world.dt
    prev = world.robot_pose[:, :2].copy()
    stuck = coordinating = 0
    for _ in range(cfg.ticks):
        loop.tick()
        moved = np.hypot(*(world.robot_pose[:, :2] - prev).T)
        prev[:] = world.robot_pose[:, :2]
        free = batch.coord.method < 0
        coordinating += int((~free).sum())
        stuck += int((free & (moved < 0.1 * step)).sum())
    total = cfg.robots * cfg.ticks
    return stuck / total, coordinating / total


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=39)
    ap.add_argument("--selector", default="repel")
    ap.add_argument("--seeds", default="1000,1001,1002")
    ap.add_argument("--world", default="teambots")
    ap.add_argument("--set", action="append", default=[])
    a = ap.parse_args()
    base = world_config(a.world)
    if a.set:
        nested: dict = {}
        for text in a.set:
            key, _, value = text.partition("=")
            section, field = key.split(".", 1)
            nested.setdefault(section, {})[field] = json.loads(value)
        base = from_mapping(nested, base)
    cfg = replace(base, robots=a.robots, selector=a.selector).validate()
    rows = [stuck_share(cfg, int(s)) for s in a.seeds.split(",")]
    print(f"{a.robots} robots, {a.selector}, {' '.join(a.set) or 'defaults'}: "
          f"stuck (not coordinating, not moving) {np.mean([r[0] for r in rows]):.3f}, "
          f"coordinating {np.mean([r[1] for r in rows]):.3f} of robot-time "
          f"(seeds {a.seeds})")


if __name__ == "__main__":
    main()
