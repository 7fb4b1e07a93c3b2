"""The worlds, as the robot and the trial config see them: the world models and the
named worlds.  Pure data; nothing of the project is imported.

* **World models** (``world.model``, docs/world.md): how bodies move and touch.
  :data:`MODELS` is their one table: each model's name and what the other packages
  read of it, its robot's :class:`Body` (how a command moves the body, what the gripper
  takes: parameters of the robot's task and methods, so that the robot's code never
  names a world) and whether pucks start clear of home.  The simulator's class of each
  model declares the name it simulates (``World.MODEL``, ``ei_sim.world.models``).
* **Named worlds** (``--world NAME``, ``world = "NAME"`` in a sweep spec): tables of
  config values on top of the config's defaults, which are the default world's
  (:data:`DEFAULT_WORLD`).  Each names the ACIM thresholds trained in it
  (:data:`ACIM_THRESHOLDS`, files shipped with the robot package).

Why here: the trial config (``ei_coordination.config``) and the robot node need the
models' names and bodies, and the simulator needs the same names; this is the package
both import downwards.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["ACIM_THRESHOLDS", "Body", "DEFAULT_MODEL", "DEFAULT_WORLD", "MODELS", "Model",
           "WORLDS", "thresholds_world"]


@dataclass(frozen=True)
class Body:
    """What a world model's robot body is to the robot's code.

    ``heading_drive``: a command is a speed and the turn that would face a wanted
    heading in one control period (``geometry.head_for``); the body turns toward it at
    most ``max_turn_rate`` and drives in reverse at once when the heading is more than
    90 deg behind, so backing away is a command along the line the robot faces.  Else
    a command is a speed and a turn rate the robot's own steering law chose
    (``geometry.steer``), and backing away is a negative speed.

    ``point_gripper``: the gripper takes a puck whose centre is within
    ``gripper_capture_radius`` of the point R ahead, and is armed (trigger mode) all the
    while the robot approaches a puck.  Else it takes one within ``gripper_range`` and
    ``gripper_fov_deg`` ahead, when the robot asks to grasp.
    """

    heading_drive: bool
    point_gripper: bool


@dataclass(frozen=True)
class Model:
    """A world model: its robot's body, and whether no puck starts within
    ``world.puck_home_clearance`` of home (where the forage behaviour never seeks one)."""

    body: Body
    puck_home_clearance: bool
    doc: str = ""


#: The world models.  ``teambots``: the paper's simulator's SimpleN150Sim, robot by
#: robot in index order (docs/world.md); ``solver``: the project's first world, pymunk's
#: contact solver between robots.
MODELS: dict[str, Model] = {
    "teambots": Model(Body(heading_drive=True, point_gripper=True), puck_home_clearance=True,
                      doc="SimpleN150Sim: moves cancelled on contact, squiggle pucks, a point gripper"),
    "solver": Model(Body(heading_drive=False, point_gripper=False), puck_home_clearance=False,
                    doc="pymunk's contact solver: robots slide round and shove each other"),
}
DEFAULT_MODEL = "teambots"

# The named worlds.  ``solver`` is the project's first world, every default the
# TeamBots world changed set back, so that it runs bit for bit as before.  A config
# file or ``--set`` still overrides any field.
#: ``direct`` is the TeamBots world as it was until 2026-12-20 (robots steering straight
#: at their goal, a method's timeout ending its event, home near a corner), kept bit for
#: bit with its committed results (docs/results/direct/).
DIRECT_ROBOT: dict[str, Any] = {"control": "direct", "event_end": "timeout", "conflict_range": 0.75,
                                "conflict_fov_deg": 180.0}
#: ``resolved`` is the default world under the event rule of 2026-12-20 to 2026-12-23 (a
#: timeout with a conflict pending restarts the manoeuvre within the same event), kept
#: with its committed results (docs/results/resolved/) and the ACIM thresholds trained
#: under it; ``centre`` is the default world with the home at the arena's centre, where
#: TeamBots' own ``forage.dsc`` puts it (docs/results/centre/).
WORLDS: dict[str, dict[str, dict[str, Any]]] = {
    "teambots": {},
    "resolved": {"robot": {"event_end": "resolved"}},
    "centre": {"world": {"home_at": [0.5, 0.5]}},
    "direct": {
        "world": {"robot_sense_range": 1.0},
        "robot": DIRECT_ROBOT,
    },
    "solver": {
        "world": {"model": "solver", "max_speed": 0.508, "puck_radius": 0.04, "puck_speed": 0.1,
                  "puck_turn_interval_s": 2.0, "home_radius": 0.6, "home_at": [0.5, 0.5],
                  "robot_sense_range": 1.0},
        "robot": {**DIRECT_ROBOT, "ignore_home_radius": 0.6, "drop_fraction": 0.8, "approach_slow_radius": 0.0,
                  "conflict_range": 0.75, "conflict_fov_deg": 180.0, "steer_gain": 2.0,
                  "wander_turn_interval_s": 5.0, "wall_margin": 0.45, "clear_ticks": 3,
                  "max_coordination_s": 10.0, "noise_angle_deg": 90.0,
                  "aggression_backoff_s": 1.5, "aggression_backoff_speed": 0.5,
                  "repel_min_distance": 0.3, "repel_max_distance": 1.5},
        "cost": {"fuel_capacity": 100.0, "motion_rate": 0.5, "noise_rate": 0.5,
                 "aggression_rate": 1.0, "repel_rate": 2.0, "unknown_multiplier": 3.0},
    },
}
DEFAULT_WORLD = "teambots"
assert not WORLDS[DEFAULT_WORLD], "the default world is the config's defaults"

#: The ACIM thresholds shipped for each named world (trained in it): files of the robot
#: package (``ei_coordination/data/``).
ACIM_THRESHOLDS: dict[str, str] = {"teambots": "data/acim_thresholds.json",
                                   "resolved": "data/acim_thresholds_resolved.json",
                                   "centre": "data/acim_thresholds_centre.json",
                                   "direct": "data/acim_thresholds_direct.json",
                                   "solver": "data/acim_thresholds_solver.json"}


def thresholds_world(model: str, control: str, event_end: str = "timeout",
                     home_at: tuple[float, ...] | list[float] = (0.12, 0.12)) -> str:
    """The named world whose ACIM thresholds a trial uses, by its world model, its
    steering (``robot.control``), its event rule (``robot.event_end``) and its home
    (``world.home_at``): the solver model's, the direct-steering TeamBots world's, the
    default world's under the rule of 2026-12-20 (``resolved``), with the home at the
    centre (``centre``), or the default world's."""
    if model == "solver":
        return "solver"
    if control == "direct":
        return "direct"
    if event_end == "resolved":
        return "resolved"
    return "centre" if list(home_at) == list(WORLDS["centre"]["world"]["home_at"]) else DEFAULT_WORLD
