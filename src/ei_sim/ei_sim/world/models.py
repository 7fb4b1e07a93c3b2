"""The world models by name (``world.model``, docs/world.md): how bodies move and touch.

``solver`` is the first world (pymunk's contact solver, :mod:`.solver`); ``teambots`` is
TeamBots' own (:mod:`.teambots`).  A new model is a subclass of
:class:`~ei_sim.world.solver.World` in a module of its own, named here and in
``ei_coordination.config.MODELS``.
"""

from __future__ import annotations

import numpy as np
from ei_coordination.config import MODELS, CostConfig, WorldConfig

from ei_sim.world.solver import World
from ei_sim.world.teambots import TeamBotsWorld

WORLD_MODELS: dict[str, type[World]] = {"solver": World, "teambots": TeamBotsWorld}
assert set(WORLD_MODELS) == set(MODELS), "config.MODELS and WORLD_MODELS name the same models"


def make_world(n_robots: int, cfg: WorldConfig, cost: CostConfig, rng: np.random.Generator) -> World:
    """The world of ``cfg.model`` with ``n_robots`` robots, placed by ``rng``."""
    return WORLD_MODELS[cfg.model](n_robots, cfg, cost, rng)
