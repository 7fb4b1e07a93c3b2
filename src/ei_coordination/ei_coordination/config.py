"""Trial configuration: frozen dataclasses with documented defaults.

The paper gives no parameter values; every default below that is not a constant of the
paper's simulator or of the Nomad N150 (docs/world.md) is the project's own choice and is
named as such in the README.  A config file (TOML or YAML) has one table per section
(``world``, ``cost``, ``robot``, ``learning``, ``acim``, ``trial``) whose keys are the
field names below; the same dotted names (``world.arena_size``) are the ROS
parameters of the nodes.  Unknown sections or keys are errors, not silently ignored.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from ei_coordination.inputs import (MAX_CONFIG_BYTES, ConfigError, check_regular_file,  # noqa: F401
                                    excerpt, parse_json, parse_yaml, read_bounded_text)
from ei_coordination.selectors import registry as selector_registry
from ei_msgs_py.records import Method
from ei_msgs_py.worlds import DEFAULT_MODEL, MODELS, WORLDS


#: how the task steers (``robot.control``): the forage control system of forage.java
#: (docs/world.md), whose avoid and swirl schemas steer round other robots, or straight
#: at the goal
CONTROLS = ("forage", "direct")
#: when a conflict event ends (``robot.event_end``, docs/world.md): when its method
#: finishes or times out, a conflict still pending beginning the next (a decision at every
#: collision, the first author's description: the default), or only once the method
#: finished with no conflict pending (the default of 2026-12-20 to 2026-12-23)
EVENT_ENDS = ("timeout", "resolved")
#: where an event's active interval ends (``robot.active_until``): when the method's
#: manoeuvre ends (the default), or once no conflict has been pending for
#: ``robot.clear_ticks`` ticks
ACTIVE_UNTILS = ("manoeuvre", "clear")
#: fields added after results were committed, at the value that reproduces those results:
#: a config hash leaves such a field out while it has that value, so the rows committed
#: before it existed keep their hashes (``ei_sim.experiments.spec.config_hash``)
HASH_NEUTRAL: dict[str, Any] = {"robot.active_until": "manoeuvre", "learning.beta_decay_s": 0.0}


@dataclass(frozen=True)
class WorldConfig:
    """The physical world.  ``model`` names how bodies move and touch: one of the world
    models of ``ei_msgs_py.worlds.MODELS`` (docs/world.md), whose robot body
    (:attr:`body`) the robot's task and methods take as parameters.
    """

    model: str = DEFAULT_MODEL
    arena_size: float = 5.0  # m, square, walled
    robot_radius: float = 0.247  # m, Nomad N150
    max_speed: float = 0.2032  # m/s: forage.java's setBaseSpeed(0.4 * 0.508), which caps every command
    max_turn_rate: float = 0.7854  # rad/s
    robot_mass: float = 50.0  # kg (solver model; only ratios matter in collisions)
    start_clearance: float = 0.05  # m kept between robots and walls at start
    stationary_pucks: int = 20
    moving_pucks: int = 20
    puck_radius: float = 0.0762  # m (forage.dsc)
    puck_speed: float = 0.61  # m/s (SquiggleBallSim)
    puck_turn_interval_s: float = 5.0  # a fixed period of new headings, or the mean of a random walk (solver model)
    vision_range: float = 1.4  # m, puck camera
    vision_fov_deg: float = 100.0
    robot_sense_range: float = 3.247  # m centre to centre, all round: forage.java's setObstacleMaxRange(3.0) to the rim, plus R
    gripper_capture_radius: float = 0.06  # m around the point R ahead (a point gripper)
    gripper_range: float = 0.35  # m from the robot centre (a cone gripper)
    gripper_fov_deg: float = 40.0  # a puck must be this close to straight ahead to grasp (a cone gripper)
    home_radius: float = 0.4  # m around the home point: delivery
    home_at: tuple[float, ...] = (0.12, 0.12)  # the home point, as fractions of the arena side: near a corner (calibrated, docs/calibration.md); x1, y1, x2, y2, ... for several homes
    puck_home_clearance: float = 0.75  # m: no puck starts closer to home (in a model that keeps it)
    dt: float = 0.1  # s, control period (the paper's simulator's 100 ms step)
    physics_substeps: int = 1
    physics_iterations: int = 10

    @property
    def body(self):
        """The model's robot body (``ei_msgs_py.worlds.Body``): what the robot's code is
        told of the world it drives in."""
        return MODELS[self.model].body

    def homes(self) -> list[tuple[float, float]]:
        """The home points (m), from ``home_at``'s pairs of fractions."""
        f = self.home_at
        return [(self.arena_size * f[k], self.arena_size * f[k + 1]) for k in range(0, len(f) - 1, 2)]

    def _farthest_from_homes(self, lo: float, hi: float) -> float:
        """How far from its nearest home the point of [lo, hi]^2 farthest from every home
        is: exact for one home (a corner), on a 65 x 65 lattice of the square otherwise."""
        homes = self.homes()
        if len(homes) == 1:
            (hx, hy), = homes
            return max(math.hypot(x - hx, y - hy) for x in (lo, hi) for y in (lo, hi))
        import numpy as np

        g = np.linspace(lo, hi, 65)
        xs, ys = np.meshgrid(g, g)
        h = np.asarray(homes)
        best = np.full(xs.shape, np.inf)
        for hx, hy in h:
            best = np.minimum(best, np.hypot(xs - hx, ys - hy))
        return float(best.max())

    @property
    def puck_margin(self) -> float:
        """How far from the walls a puck's centre starts (m)."""
        return self.puck_radius + 0.05

    @property
    def puck_clearance(self) -> float:
        """How far from home a puck's centre starts at least (m): outside the home region,
        and, in a model that keeps it (``Model.puck_home_clearance``), outside
        ``puck_home_clearance`` too (the forage behaviour would never seek a puck there)."""
        clear = self.home_radius + self.puck_radius
        return max(clear, self.puck_home_clearance) if MODELS[self.model].puck_home_clearance else clear

    def validate(self) -> None:
        if self.model not in MODELS:
            raise ConfigError(f"unknown world.model {excerpt(self.model)}; expected one of {', '.join(MODELS)}")
        _positive(self, "arena_size", "robot_radius", "max_speed", "max_turn_rate", "robot_mass",
                  "puck_radius", "vision_range", "vision_fov_deg", "robot_sense_range",
                  "gripper_range", "gripper_capture_radius", "home_radius", "dt",
                  "puck_home_clearance",
                  "puck_turn_interval_s")
        _nonnegative(self, "stationary_pucks", "moving_pucks", "puck_speed", "start_clearance")
        if self.physics_substeps < 1 or self.physics_iterations < 1:
            raise ConfigError("world.physics_substeps and world.physics_iterations must be >= 1")
        if self.home_radius * 2 >= self.arena_size:
            raise ConfigError("world.home_radius must leave room in the arena")
        if not (2 <= len(self.home_at) <= 2 * MAX_HOMES and len(self.home_at) % 2 == 0) or \
                not all(0.0 <= f <= 1.0 for f in self.home_at):
            raise ConfigError(f"world.home_at must be pairs of fractions of the arena side in [0, 1] "
                              f"(x, y of each home, at most {MAX_HOMES}), got {list(self.home_at)[:4]}")
        if self.arena_size <= 2 * self.puck_margin or \
                self.arena_size <= 2 * (self.robot_radius + self.start_clearance):
            raise ConfigError(f"a {self.arena_size:g} m arena has no room for robots of radius "
                              f"{self.robot_radius:g} m and pucks of radius {self.puck_radius:g} m")
        # pucks start outside a clearance disc round home: some of the arena must be left
        lo, hi = self.puck_margin, self.arena_size - self.puck_margin
        clear = self.puck_clearance
        if (self.stationary_pucks + self.moving_pucks) and self._farthest_from_homes(lo, hi) <= clear * 1.05:
            raise ConfigError(f"no room for pucks: they start more than {clear:g} m from home, "
                              f"and no point of the {self.arena_size:g} m arena is")
        if not 0 < self.vision_fov_deg <= 360:
            raise ConfigError("world.vision_fov_deg must be in (0, 360]")

    def max_robots(self) -> int:
        """A conservative bound on how many robots fit at random start poses."""
        usable = self.arena_size - 2 * (self.robot_radius + self.start_clearance)
        pitch = 2 * self.robot_radius + self.start_clearance
        return max(0, int(usable // pitch) + 1) ** 2


@dataclass(frozen=True)
class CostConfig:
    """Fuel model.  ``scenario`` is none | known | unknown (issue 3, paper Fig. 2).

    none: no resource costs at all (gauge never moves, no limit).
    known: motion burns ``motion_rate`` per metre driven and each coordination method
    burns its nominal rate per second of coordination; a robot with an empty tank
    stops where it is and stays an obstacle.
    unknown: as known, but the coordination methods actually burn
    ``unknown_multiplier`` times their nominal rates; ACIM keeps the thresholds it
    learned under the nominal rates, EI measures what it spends.

    A method's nominal rate is its own: registered with the method, in its module
    (``methods.register(..., rate=...)``), and set in a config as ``<label>_rate``
    (``cost.noise_rate``, a plugin's ``cost.wait_rate``): the keys of :attr:`rates`, a
    mapping from each registered method to its rate (every method, in code order; one
    a config leaves out keeps its registered rate).  ``cost.noise_rate`` also reads as an
    attribute.
    """

    scenario: str = "none"
    fuel_capacity: float = 800.0  # units per robot: calibrated (docs/calibration.md, T5); the solver world keeps 100
    motion_rate: float = 0.5  # units per metre driven
    rates: tuple[tuple[str, float], ...] = ()  # (method label, nominal units per second of coordinating with it)
    unknown_multiplier: float = 3.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "rates", method_rates(self.rates))

    def __getattr__(self, name: str) -> float:
        """``cost.noise_rate``: the rate of the method ``noise``."""
        if name.endswith("_rate") and name != "_rate":
            for label, rate in self.__dict__.get("rates", ()):
                if name == f"{label}_rate":
                    return rate
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def validate(self) -> None:
        if self.scenario not in ("none", "known", "unknown"):
            raise ConfigError(f"unknown cost scenario {excerpt(self.scenario)}; expected none, known or unknown")
        _positive(self, "fuel_capacity")
        _nonnegative(self, "motion_rate", *(f"{label}_rate" for label, _ in self.rates),
                     "unknown_multiplier")
        lo, hi = RATE_RANGE
        for label, rate in self.rates:
            if not lo <= rate <= hi:
                raise ConfigError(f"cost.{label}_rate must be a number in [{lo:g}, {hi:g}], got {excerpt(rate)}")

    def nominal_rates(self) -> tuple[float, ...]:
        """Nominal coordination burn rates indexed by Method."""
        return tuple(rate for _, rate in self.rates)

    def actual_rates(self) -> tuple[float, ...]:
        """What the world really burns per second of each method."""
        if self.scenario == "none":
            return tuple(0.0 for _ in self.rates)
        k = self.unknown_multiplier if self.scenario == "unknown" else 1.0
        return tuple(k * r for r in self.nominal_rates())

    def actual_motion_rate(self) -> float:
        return 0.0 if self.scenario == "none" else self.motion_rate

    @property
    def limited(self) -> bool:
        return self.scenario != "none"


RATE_RANGE = (0.0, 1e6)  # a method's nominal fuel rate (cost.<label>_rate)


def method_rates(given: Any = ()) -> tuple[tuple[str, float], ...]:
    """Every registered method's nominal rate, in code order: ``given``'s (pairs or a
    mapping, label -> rate), else the rate the method registered.  A label that is no
    registered method is a :class:`ConfigError`."""
    from ei_coordination.methods import registry

    given = dict(given)
    specs = registry.specs()
    unknown = set(given) - {s.label for s in specs}
    if unknown:
        raise ConfigError(f"cost: no coordination method {excerpt(sorted(unknown)[0])} to give a rate "
                          f"(methods: {', '.join(s.label for s in specs)})")
    return tuple((s.label, given.get(s.label, s.rate)) for s in specs)


def rate_keys() -> dict[str, str]:
    """The config keys of the methods' rates (``noise_rate``) -> their method's label."""
    from ei_coordination.methods import registry

    return {f"{s.label}_rate": s.label for s in registry.specs()}


@dataclass(frozen=True)
class RobotConfig:
    """The robot's task behaviour, conflict detector and the three methods."""

    control: str = "forage"  # the task's steering: forage (forage.java's Clay schemas) | direct
    event_end: str = "timeout"  # an event ends when its method finishes or times out | resolved: also no conflict pending
    active_until: str = "manoeuvre"  # the active interval ends with the manoeuvre | clear: no conflict pending for clear_ticks
    conflict_range: float = 0.57  # m centre to centre: a pending collision (calibrated; inside the avoid schema's 2R + 0.1)
    conflict_fov_deg: float = 90.0  # the other robot must be within this cone ahead (calibrated)
    avoid_sphere: float = 1.5  # m to the obstacle's rim: v_Avoid_va's sphere of influence (forage.java)
    avoid_safety: float = 0.1  # m beyond R: v_Avoid_va's safety zone, R + 0.1
    swirl_sphere: float = 2.0  # m: v_Swirl_vav's sphere of influence
    swirl_safety: float = 0.22  # m beyond R: swirl round the target and home, R + 0.22
    swirl_noise_safety: float = 0.1  # m beyond R: swirl round the noise vector, R + 0.1
    task_noise_weight: float = 0.2  # the noise vector's weight while acquiring or delivering
    steer_gain: float = 2.0  # turn rate per radian of heading error
    wander_turn_interval_s: float = 5.0  # mean time between wander heading changes
    wall_margin: float = 0.45  # m: wander turns back inward closer than this to a wall
    clear_ticks: int = 3  # ticks without a pending collision that end Noise / winning Aggression
    max_coordination_s: float = 10.0  # any method gives up after this long
    noise_angle_deg: float = 90.0  # Noise: heading perturbation, uniform in +-this
    aggression_backoff_s: float = 1.5  # Aggression: the lower level reverses this long
    aggression_backoff_speed: float = 0.5  # as a fraction of max speed
    repel_min_distance: float = 0.3  # m, Repel: distance to move away, uniform in [min, max]
    repel_max_distance: float = 1.5
    ignore_home_radius: float = 0.75  # m: pucks this close to home are not sought (forage.java)
    drop_fraction: float = 1.0  # put a carried puck down within this fraction of world.home_radius
    approach_slow_radius: float = 0.4  # m: slow down linearly within this of a target (0: never)

    def validate(self) -> None:
        if self.control not in CONTROLS:
            raise ConfigError(f"unknown robot.control {excerpt(self.control)}; expected one of {', '.join(CONTROLS)}")
        if self.event_end not in EVENT_ENDS:
            raise ConfigError(f"unknown robot.event_end {excerpt(self.event_end)}; expected one of {', '.join(EVENT_ENDS)}")
        if self.active_until not in ACTIVE_UNTILS:
            raise ConfigError(f"unknown robot.active_until {excerpt(self.active_until)}; "
                              f"expected one of {', '.join(ACTIVE_UNTILS)}")
        if self.avoid_safety >= self.avoid_sphere or self.swirl_safety >= self.swirl_sphere or \
                self.swirl_noise_safety >= self.swirl_sphere:
            raise ConfigError("robot.avoid_safety and the swirl safety zones must lie inside their spheres "
                              "(robot.avoid_sphere, robot.swirl_sphere)")
        if not 0.0 < self.drop_fraction <= 1.0:
            raise ConfigError(f"robot.drop_fraction must be in (0, 1], got {self.drop_fraction}")
        _nonnegative(self, "ignore_home_radius", "approach_slow_radius")
        _positive(self, "conflict_range", "conflict_fov_deg", "steer_gain",
                  "wander_turn_interval_s", "max_coordination_s", "aggression_backoff_s",
                  "aggression_backoff_speed", "repel_max_distance")
        _nonnegative(self, "wall_margin", "noise_angle_deg", "repel_min_distance")
        if self.clear_ticks < 1:
            raise ConfigError("robot.clear_ticks must be >= 1")
        if self.repel_min_distance > self.repel_max_distance:
            raise ConfigError("robot.repel_min_distance must not exceed robot.repel_max_distance")


@dataclass(frozen=True)
class LearningConfig:
    """Stateless Q-learning with EI as the reward (paper, Sec. III-B).

    Q(a) <- Q(a) + rho * (R - gamma * Q(a)), R = -EI; epsilon-greedy with rate beta.
    The paper names the parameters but gives no values; it says the learning rate was
    very high so robots keep adapting.  These defaults are ours.
    """

    rho: float = 0.8
    gamma: float = 1.0
    beta: float = 0.1
    fuel_weight: float = 0.1  # C = fuel_weight * fuel spent in the active interval
    q_init: float = 0.0
    beta_decay_s: float = 0.0  # 0: a constant beta; else beta halves every this many seconds

    def validate(self) -> None:
        if not (0.0 < self.rho <= 1.0):
            raise ConfigError(f"learning.rho must be in (0, 1], got {self.rho}")
        if not (0.0 <= self.beta <= 1.0):
            raise ConfigError(f"learning.beta must be in [0, 1], got {self.beta}")
        if not (0.0 < self.gamma <= 2.0):
            raise ConfigError(f"learning.gamma must be in (0, 2], got {self.gamma}")
        _nonnegative(self, "fuel_weight", "beta_decay_s")


@dataclass(frozen=True)
class AcimConfig:
    """ACIM (Rosenfeld et al.): offline-learned CCC thresholds."""

    thresholds_file: str = ""  # empty: the thresholds shipped with the project
    window_s: float = 30.0  # CCC is measured over this recent window
    fuel_weight: float = 0.1  # weight of fuel in the fuel-aware CCC

    def validate(self) -> None:
        _positive(self, "window_s")
        _nonnegative(self, "fuel_weight")


def unknown_selector(name: Any) -> str:
    """The one line that refuses selector ``name``."""
    why = selector_registry.explain(name)
    if why:
        return f"selector {excerpt(name)}: {why}"
    families = "".join(f", {f}:METHOD=P,..." for f in selector_registry.families())
    return f"unknown selector {excerpt(name)}; expected one of {', '.join(selector_names())}{families}"


def selector_names() -> tuple[str, ...]:
    """The registered selectors (:mod:`ei_coordination.selectors.registry`), in table order."""
    return selector_registry.names()


@dataclass(frozen=True)
class TrialConfig:
    robots: int = 5
    selector: str = "repel"
    duration_s: float = 1200.0
    checkpoints_s: tuple[float, ...] = (600.0, 1200.0)
    world: WorldConfig = field(default_factory=WorldConfig)
    cost: CostConfig = field(default_factory=CostConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    learning: LearningConfig = field(default_factory=LearningConfig)
    acim: AcimConfig = field(default_factory=AcimConfig)

    def validate(self) -> "TrialConfig":
        if self.robots < 1:
            raise ConfigError(f"robots must be >= 1, got {excerpt(self.robots)}")
        if selector_registry.get(self.selector) is None:
            raise ConfigError(unknown_selector(self.selector))
        if not (self.duration_s > 0 and math.isfinite(self.duration_s)):
            raise ConfigError(f"duration must be a positive number of seconds, got {excerpt(self.duration_s)}")
        if any(not (c >= 0) for c in self.checkpoints_s):
            raise ConfigError("checkpoints must be non-negative seconds")
        if len(self.checkpoints_s) > MAX_CHECKPOINTS or any(c > RANGES["duration_s"][1] for c in self.checkpoints_s):
            raise ConfigError(f"at most {MAX_CHECKPOINTS} checkpoints, each at most {RANGES['duration_s'][1]:g} s")
        _check_ranges(self, "")
        for name, section in (("world", self.world), ("cost", self.cost), ("robot", self.robot),
                              ("learning", self.learning), ("acim", self.acim)):
            section.validate()
            _check_ranges(section, f"{name}.")
        if not 1 <= self.ticks <= MAX_TICKS:
            raise ConfigError(f"a trial of {self.duration_s:g} s at world.dt = {self.world.dt:g} s is "
                              f"{self.ticks} ticks; it must be 1 to {MAX_TICKS}")
        fit = self.world.max_robots()
        if self.robots > fit:
            raise ConfigError(f"{self.robots} robots do not fit in a {self.world.arena_size:g} m arena "
                              f"(at most {fit}: robots start world.start_clearance = "
                              f"{self.world.start_clearance:g} m apart)")
        return self

    def check_dense(self) -> "TrialConfig":
        """The ROS graph's simulator senses for all robots at once, densely (one column per
        puck and per robot); refuse a world whose dense observation would not fit in
        ``MAX_DENSE_BYTES``.  The headless runner senses row by row and has no such limit."""
        n, m = self.robots, self.world.stationary_pucks + self.world.moving_pucks
        dense = n * m * 17 + n * n * 49  # bytes of one dense all-robot observation
        if dense > MAX_DENSE_BYTES:
            raise ConfigError(f"{n} robots and {m} pucks: the ROS graph's all-robot observation "
                              f"would take {dense / 2 ** 30:.1f} GiB (at most {MAX_DENSE_BYTES >> 30})")
        return self

    @property
    def ticks(self) -> int:
        return int(round(self.duration_s / self.world.dt))

    def checkpoint_ticks(self) -> dict[str, int]:
        """Checkpoint label (seconds, as in the JSON summary) -> tick."""
        return {_label(c): int(round(c / self.world.dt)) for c in self.checkpoints_s}

    @property
    def learner_fuel_weight(self) -> float:
        """Fuel weight in EI's C for this trial's selector (ei-nofuel: C = 0)."""
        spec = selector_registry.get(self.selector)
        return self.learning.fuel_weight if spec is None or spec.fuel_in_ei else 0.0


# Named worlds (``--world NAME``): the tables of ``ei_msgs_py.worlds.WORLDS``, on top of
# the dataclass defaults (the default world's).


#: named robot densities (robots per square metre): the paper's 39 robots in 5 x 5 m
DENSITIES = {"paper": 39 / 25.0}
PAPER_PUCKS_PER_ROBOT = 40 / 39  # the paper's 40 pucks for 39 robots
HOME_TILE = 5.0  # m: a world at a density has one home per tile of about this side
#: the fields a density sets (the arena, the pucks, the homes)
DENSITY_FIELDS = ("world.arena_size", "world.stationary_pucks", "world.moving_pucks", "world.home_at")


def parse_density(text: str) -> float:
    """``paper`` or a number of robots per square metre; ConfigError otherwise."""
    if text in DENSITIES:
        return DENSITIES[text]
    try:
        value = float(text)
    except (TypeError, ValueError):
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise ConfigError(f"a density is 'paper' or a positive number of robots per square "
                          f"metre, not {excerpt(text)}")
    return value


def at_density(cfg: TrialConfig, density: float) -> TrialConfig:
    """``cfg`` with a world sized for its robots at ``density`` robots per m^2: the arena's
    side ``sqrt(N / density)``, the paper's 40 pucks for 39 robots (its share of moving
    ones kept from ``cfg``), and one home per tile of about 5 x 5 m (``HOME_TILE``), at the
    place within its tile that ``cfg``'s first home has within the arena.  At the paper's
    density 39 robots get exactly the paper's world (5 m, 20 + 20 pucks, one home).
    ConfigError (one line) when the world leaves no room."""
    w = cfg.world
    n = cfg.robots
    if not (math.isfinite(density) and density > 0):
        raise ConfigError(f"the density must be a positive number of robots per square metre, not {density!r}")
    side = math.sqrt(n / density)
    pucks = round(PAPER_PUCKS_PER_ROBOT * n)
    base = w.stationary_pucks + w.moving_pucks
    moving = round(pucks * (w.moving_pucks / base if base else 0.5))
    tiles = max(1, round(side / HOME_TILE))
    if tiles * tiles > MAX_HOMES:
        raise ConfigError(f"{n} robots at {density:g} per m^2 need {tiles * tiles} homes "
                          f"(at most {MAX_HOMES})")
    fx, fy = w.home_at[0], w.home_at[1]
    homes = tuple(v for j in range(tiles) for i in range(tiles)
                  for v in ((i + fx) / tiles, (j + fy) / tiles))
    if not math.isfinite(side) or side > RANGES["world.arena_size"][1]:
        raise ConfigError(f"{n} robots at {density:g} per m^2 need a {side:g} m arena "
                          f"(at most {RANGES['world.arena_size'][1]:g})")
    world = replace(w, arena_size=side, stationary_pucks=pucks - moving, moving_pucks=moving,
                    home_at=homes)
    out = replace(cfg, world=world)
    fit = world.max_robots() if side > 2 * (w.robot_radius + w.start_clearance) else 0
    if n > fit:
        raise ConfigError(f"{n} robots at {density:g} per m^2 leave no room: a {side:.3g} m arena "
                          f"holds at most {fit} (robots start world.start_clearance = "
                          f"{w.start_clearance:g} m apart)")
    return out.validate()


def world_config(name: str, base: TrialConfig | None = None) -> TrialConfig:
    """The named world's defaults (on ``base``, default ``TrialConfig()``)."""
    if name not in WORLDS:
        raise ConfigError(f"unknown world {excerpt(name)}; expected one of {', '.join(WORLDS)}")
    return from_mapping(WORLDS[name], base or TrialConfig(), where=f"world {name}")


def _label(seconds: float) -> str:
    return str(int(seconds)) if float(seconds).is_integer() else repr(float(seconds))


SECTIONS = {"world": WorldConfig, "cost": CostConfig, "robot": RobotConfig,
            "learning": LearningConfig, "acim": AcimConfig}
TOP_LEVEL = {f.name for f in fields(TrialConfig)} - set(SECTIONS)


#: Every number's range (inclusive): what the simulation can represent and run, with room
#: for swarms (issue 16) but not for overflow, a trial that never ends or a world that does
#: not fit in memory.  Checked after each section's own checks (docs/choices.md).
RANGES: dict[str, tuple[float, float]] = {
    "robots": (1, 100_000), "duration_s": (1e-3, 1e7),
    "world.arena_size": (0.1, 10_000.0), "world.robot_radius": (1e-3, 10.0),
    "world.max_speed": (1e-6, 100.0), "world.max_turn_rate": (1e-6, 100.0),
    "world.robot_mass": (1e-6, 1e9), "world.start_clearance": (0.0, 10.0),
    "world.stationary_pucks": (0, 100_000), "world.moving_pucks": (0, 100_000),
    "world.puck_radius": (1e-4, 10.0), "world.puck_speed": (0.0, 100.0),
    "world.puck_turn_interval_s": (1e-3, 1e7), "world.vision_range": (1e-3, 10_000.0),
    "world.vision_fov_deg": (1e-6, 360.0), "world.robot_sense_range": (1e-3, 10_000.0),
    "world.gripper_capture_radius": (1e-4, 10.0), "world.gripper_range": (1e-4, 10.0),
    "world.gripper_fov_deg": (1e-6, 360.0), "world.home_radius": (1e-3, 5_000.0),
    "world.puck_home_clearance": (0.0, 10_000.0), "world.dt": (1e-4, 10.0),
    "world.physics_substeps": (1, 1000), "world.physics_iterations": (1, 1000),
    "cost.fuel_capacity": (1e-9, 1e12), "cost.motion_rate": (0.0, 1e6),
    "cost.unknown_multiplier": (0.0, 1e6),
    "robot.conflict_range": (1e-3, 10_000.0), "robot.conflict_fov_deg": (1e-6, 360.0),
    "robot.steer_gain": (1e-6, 1e6), "robot.wander_turn_interval_s": (1e-3, 1e7),
    "robot.wall_margin": (0.0, 10_000.0), "robot.clear_ticks": (1, 1_000_000),
    "robot.max_coordination_s": (1e-3, 1e7), "robot.noise_angle_deg": (0.0, 360.0),
    "robot.aggression_backoff_s": (1e-3, 1e7), "robot.aggression_backoff_speed": (1e-6, 1.0),
    "robot.repel_min_distance": (0.0, 10_000.0), "robot.repel_max_distance": (1e-6, 10_000.0),
    "robot.ignore_home_radius": (0.0, 10_000.0), "robot.approach_slow_radius": (0.0, 10_000.0),
    "robot.avoid_sphere": (1e-6, 10_000.0), "robot.avoid_safety": (0.0, 10_000.0),
    "robot.swirl_sphere": (1e-6, 10_000.0), "robot.swirl_safety": (0.0, 10_000.0),
    "robot.swirl_noise_safety": (0.0, 10_000.0), "robot.task_noise_weight": (0.0, 1e6),
    "learning.fuel_weight": (0.0, 1e6), "learning.q_init": (-1e6, 1e6),
    "learning.beta_decay_s": (0.0, 1e7),
    "acim.window_s": (1e-3, 1e7), "acim.fuel_weight": (0.0, 1e6),
}
MAX_TICKS = 100_000_000  # a trial's length in control periods
MAX_CHECKPOINTS = 100
MAX_HOMES = 4096  # home regions of one world (world.home_at holds two numbers a home)
MAX_TUPLE = 2 * MAX_HOMES  # numbers in any list-valued field
MAX_DENSE_BYTES = 4 << 30  # the dense all-robot observation of the ROS graph's simulator


def _check_ranges(obj: Any, prefix: str) -> None:
    for f in fields(obj):
        key = f"{prefix}{f.name}"
        if key not in RANGES:
            continue
        v = getattr(obj, f.name)
        lo, hi = RANGES[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (lo <= v <= hi):
            raise ConfigError(f"{key} must be a number in [{lo:g}, {hi:g}], got {excerpt(v)}")


def _positive(obj: Any, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        if not (v > 0 and math.isfinite(v)):
            raise ConfigError(f"{_section_of(obj)}.{n} must be > 0, got {excerpt(v)}")


def _nonnegative(obj: Any, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        if not (v >= 0 and math.isfinite(v)):
            raise ConfigError(f"{_section_of(obj)}.{n} must be >= 0, got {excerpt(v)}")


def _section_of(obj: Any) -> str:
    for name, cls in SECTIONS.items():
        if isinstance(obj, cls):
            return name
    return "trial"


def _coerce(cls: type, name: str, value: Any, where: str) -> Any:
    """Check a file value against the field's type (int, float, str, tuple of floats)."""
    ftype = {f.name: f.type for f in fields(cls)}[name]
    ftype = ftype if isinstance(ftype, str) else getattr(ftype, "__name__", str(ftype))
    try:
        if ftype == "float":
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise TypeError
            return float(value)
        if ftype == "int":
            if isinstance(value, bool) or not isinstance(value, int):
                raise TypeError
            return value
        if ftype == "str":
            if not isinstance(value, str):
                raise TypeError
            return value
        if ftype.startswith("tuple"):
            if not isinstance(value, (list, tuple)) or len(value) > MAX_TUPLE:
                raise TypeError
            if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value):
                raise TypeError
            return tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: expected {ftype}, got {excerpt(value)}") from None
    return value


def _apply(cls: type, base: Any, table: Any, where: str) -> Any:
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: expected a table of keys")
    known = {f.name for f in fields(cls)}
    rates = rate_keys() if cls is CostConfig else {}
    if rates:
        known = (known - {"rates"}) | set(rates)
    updates: dict[str, Any] = {}
    given: dict[str, float] = {}
    for k, v in table.items():
        if k not in known:
            raise ConfigError(f"{where}: unknown key {excerpt(k)}{_valid(k, known)}")
        if k in rates:
            given[rates[k]] = _coerce_float(v, f"{where}.{k}")
        else:
            updates[k] = _coerce(cls, k, v, f"{where}.{k}")
    if given:
        updates["rates"] = {**dict(base.rates), **given}
    return replace(base, **updates)


def _coerce_float(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where}: expected float, got {excerpt(value)}")
    return float(value)


def _valid(key: Any, names) -> str:
    """The tail of an unknown-key error: the closest name, then every valid one."""
    import difflib

    names = sorted(names)
    close = difflib.get_close_matches(str(key), names, n=1) if isinstance(key, str) else []
    return ((f"; did you mean {close[0]!r}?" if close else "")
            + f" (valid: {', '.join(names)})")


def from_mapping(data: dict, base: TrialConfig | None = None, where: str = "config") -> TrialConfig:
    """Build a config from nested tables (as parsed from TOML/YAML/JSON)."""
    cfg = base or TrialConfig()
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a table at the top level")
    top = {}
    sections = {}
    for k, v in data.items():
        if k in SECTIONS:
            sections[k] = v
        elif k == "trial":
            if not isinstance(v, dict):
                raise ConfigError(f"{where}: [trial] must be a table")
            top.update(v)
        elif k in TOP_LEVEL:
            top[k] = v
        else:
            raise ConfigError(f"{where}: unknown section or key {excerpt(k)}"
                              f"{_valid(k, [*TOP_LEVEL, *SECTIONS])}")
    for k in top:
        if k not in TOP_LEVEL:
            raise ConfigError(f"{where}: unknown key trial.{excerpt(k)}")
    cfg = _apply(TrialConfig, cfg, top, where) if top else cfg
    for name, table in sections.items():
        cfg = replace(cfg, **{name: _apply(SECTIONS[name], getattr(cfg, name), table, f"{where} [{name}]")})
    return cfg


def load_file(path: str | Path, base: TrialConfig | None = None) -> TrialConfig:
    """Load a TOML (.toml) or YAML (.yaml/.yml) or JSON (.json) config file."""
    p = Path(path)
    text = read_bounded_text(p, "config file")
    try:
        if p.suffix in (".yaml", ".yml"):
            data = parse_yaml(text) or {}
        elif p.suffix == ".json":
            data = parse_json(text)
        else:
            data = tomllib.loads(text)
    except ConfigError as e:
        raise ConfigError(f"malformed config file {excerpt(str(p))}: {e}") from None
    except (Exception, RecursionError) as e:  # every parser has its own error class; all mean "malformed"
        first = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise ConfigError(f"malformed config file {excerpt(str(p))}: {first[:120]}") from None
    return from_mapping(data, base, where=str(p))


def to_mapping(cfg: TrialConfig) -> dict:
    """Nested plain dict (JSON/TOML-ready), the inverse of :func:`from_mapping`."""
    d = dataclasses.asdict(cfg)
    d["checkpoints_s"] = list(cfg.checkpoints_s)
    cost = d["cost"]  # each method's rate under its own key, where the field stands
    d["cost"] = {kk: vv for k, v in cost.items()
                 for kk, vv in ({f"{label}_rate": rate for label, rate in cfg.cost.rates}.items()
                                if k == "rates" else ((k, v),))}
    return d


def flatten(cfg: TrialConfig) -> dict[str, Any]:
    """Dotted names -> values: the ROS parameter names and the results-table columns."""
    out: dict[str, Any] = {}
    for k, v in to_mapping(cfg).items():
        if isinstance(v, dict):
            for kk, vv in v.items():
                out[f"{k}.{kk}"] = vv
        else:
            out[k] = v
    return out


def selector_method(selector: str) -> Method | None:
    """The fixed method of a fixed-method selector name, else None."""
    try:
        return Method.parse(selector)
    except ValueError:
        return None
