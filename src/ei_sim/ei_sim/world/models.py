"""The simulator's class of each world model (``world.model``, docs/world.md): how bodies
move and touch.

The world models are one table, ``ei_msgs_py.worlds.MODELS`` (each one's name, and what
the robot and the config read of it); each class here declares the name of the model it
simulates (``MODEL``): ``solver``, the first world (pymunk's contact solver,
:class:`~ei_sim.world.solver.World`), and TeamBots' own
(:class:`~ei_sim.world.teambots.TeamBotsWorld`).  A new model is an entry in that table
and a subclass of :class:`~ei_sim.world.solver.World` in a module of its own, listed in
``CLASSES``.
"""

from __future__ import annotations

import numpy as np
from ei_coordination.config import ConfigError, CostConfig, WorldConfig, excerpt

from ei_sim.world.solver import World
from ei_sim.world.teambots import TeamBotsWorld

CLASSES: tuple[type[World], ...] = (World, TeamBotsWorld)
#: the class of each world model, by the name it declares
WORLD_MODELS: dict[str, type[World]] = {cls.MODEL: cls for cls in CLASSES}


def make_world(n_robots: int, cfg: WorldConfig, cost: CostConfig, rng: np.random.Generator) -> World:
    """The world of ``cfg.model`` with ``n_robots`` robots, placed by ``rng``."""
    cls = WORLD_MODELS.get(cfg.model)
    if cls is None:  # a model of the table that no class simulates
        raise ConfigError(f"world model {excerpt(cfg.model)} has no simulator class "
                          f"(ei_sim.world.models.CLASSES)")
    return cls(n_robots, cfg, cost, rng)
