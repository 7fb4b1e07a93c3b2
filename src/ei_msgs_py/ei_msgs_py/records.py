"""The records that cross the robot/simulator boundary, as pure dataclasses.

This module is the project's interface definition, the way a ``*_msgs`` package is
in ROS 2: the pure core (``ei_coordination``, ``ei_sim.world.solver``) builds and consumes
these records; the codecs in :mod:`ei_msgs_py.codecs` turn them into ROS messages.
Nothing here imports rclpy or any message package.

Every record is a *batch*: arrays whose first axis is the robot.  The headless runner
passes all N robots at once; a robot node passes a batch of one.  Variable-length
sensor contacts (pucks and robots a robot sees) are padded columns with a mask; the
column order is the order of the simulator's object indices, in both runners, so that
the controller's reductions (min/argmin) give bit-identical results either way.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import EnumMeta, IntEnum

import numpy as np


class _Methods(EnumMeta):
    """IntEnum's metaclass, with the membership test Python 3.12 gives every enum:
    ``2 in Method`` is whether 2 is a member's value (3.11 raises TypeError)."""

    def __contains__(cls, value) -> bool:
        if isinstance(value, cls):
            return True
        try:
            return value in cls._value2member_map_
        except TypeError:  # unhashable: no member's value
            return False


#: each method's colours, by code: (``color`` for figures, ``rgba`` for arena markers)
_STYLE: dict[int, tuple[str, tuple[float, float, float, float]]] = {}


class Method(IntEnum, metaclass=_Methods):
    """A spatial-coordination method: the paper's three (after Rosenfeld et al. 2008),
    then any a plugin adds (``ei_coordination.methods``, docs/extending.md).

    An ``IntEnum``: its value is its code (the value of ``Command.method``, the index of
    its fuel rate and of its Q value); ``label`` is its name in lower case (config
    values, event files, plot legends); ``color`` and ``rgba`` its colours (plots, the
    arena markers), given once, by :meth:`register`.  The codes are dense, in
    registration order: 0, 1, 2 are Noise, Aggression and Repel; :meth:`register` adds a
    plugin's member after them.
    """

    NOISE = 0
    AGGRESSION = 1
    REPEL = 2

    @property
    def label(self) -> str:
        return self._name_.lower()

    @property
    def color(self) -> str:
        return _STYLE[self._value_][0]

    @property
    def rgba(self) -> tuple[float, float, float, float]:
        return _STYLE[self._value_][1]

    @classmethod
    def _missing_(cls, value):
        try:  # a code given as another number type or as text, as int() reads it
            return cls._value2member_map_.get(int(value))
        except (TypeError, ValueError):
            return None

    @classmethod
    def parse(cls, name: str) -> "Method":
        try:
            return cls[name.upper()]
        except (KeyError, AttributeError):
            raise ValueError(f"unknown coordination method {name!r}; expected one of "
                             f"{', '.join(m.label for m in cls)}") from None

    @classmethod
    def register(cls, label: str, color: str | None = None,
                 rgba: tuple[float, float, float, float] | None = None) -> "Method":
        """The member called ``label``: a new one, with the next code and these colours
        (grey by default), or the one it is already; its colours are given once (a
        second call that gives other colours is a ValueError, not ignored)."""
        if not isinstance(label, str) or not label.isidentifier() or label != label.lower():
            raise ValueError(f"a method's label must be a lower-case identifier, not {label!r}")
        name = label.upper()
        if name in cls._member_map_:
            m = cls._member_map_[name]
            if color is not None or rgba is not None:
                style = (color or "#7f7f7f", tuple(rgba or (0.5, 0.5, 0.5, 1.0)))
                if m._value_ in _STYLE and _STYLE[m._value_] != style:
                    raise ValueError(f"method {label!r} has its colours already: {_STYLE[m._value_]}")
                _STYLE[m._value_] = style
            return m
        if hasattr(cls, name):
            raise ValueError(f"a method cannot be called {label!r} (a name of the class)")
        m = int.__new__(cls, len(cls._member_names_))
        m._name_, m._value_, m.__objclass__ = name, int(m), cls
        m._sort_order_ = len(cls._member_names_)
        cls._member_names_.append(name)
        cls._member_map_[name] = m
        cls._value2member_map_[m._value_] = m
        type.__setattr__(cls, name, m)  # EnumMeta refuses to set a member's name
        _STYLE[m._value_] = (color or "#7f7f7f", tuple(rgba or (0.5, 0.5, 0.5, 1.0)))
        return m


_STYLE.update({0: ("#d4a017", (0.95, 0.80, 0.10, 1.0)),  # yellow
               1: ("#d62728", (0.90, 0.15, 0.15, 1.0)),  # red
               2: ("#7b3fbf", (0.60, 0.25, 0.85, 1.0))})  # purple
BUILTIN_METHODS = (Method.NOISE, Method.AGGRESSION, Method.REPEL)  # the paper's, codes 0-2


NO_METHOD = -1  # value of Command.method when the robot is not coordinating


@dataclass
class Observation:
    """What each robot of the batch senses at one tick (its local view only).

    Shapes: B robots, K puck columns, L robot columns.  Vectors are world-frame
    offsets from the observing robot's centre (metres); velocities are world-frame
    (m/s).  ``puck_mask``/``robot_mask`` say which columns are real contacts.
    """

    tick: int
    robot_id: np.ndarray  # (B,) int
    pose: np.ndarray  # (B, 3) x, y, theta (rad)
    velocity: np.ndarray  # (B, 3) vx, vy, omega
    fuel: np.ndarray  # (B,) fuel gauge reading
    carrying: np.ndarray  # (B,) bool
    home: np.ndarray  # (B, 2) offset to the centre of the home region
    puck_offset: np.ndarray  # (B, K, 2)
    puck_mask: np.ndarray  # (B, K) bool
    robot_offset: np.ndarray  # (B, L, 2)
    robot_velocity: np.ndarray  # (B, L, 2)
    robot_signal: np.ndarray  # (B, L) displayed signal (aggression level, 0 = none)
    robot_ids: np.ndarray  # (B, L) int, id of the robot in each column (-1 padding)
    robot_mask: np.ndarray  # (B, L) bool

    @property
    def size(self) -> int:
        return int(self.robot_id.shape[0])

    def row(self, i: int) -> "Observation":
        """Robot i's observation as a batch of one, padding columns dropped."""
        pk = self.puck_mask[i]
        rk = self.robot_mask[i]
        return Observation(
            tick=self.tick,
            robot_id=self.robot_id[i:i + 1].copy(),
            pose=self.pose[i:i + 1].copy(),
            velocity=self.velocity[i:i + 1].copy(),
            fuel=self.fuel[i:i + 1].copy(),
            carrying=self.carrying[i:i + 1].copy(),
            home=self.home[i:i + 1].copy(),
            puck_offset=self.puck_offset[i][pk][None],
            puck_mask=np.ones((1, int(pk.sum())), dtype=bool),
            robot_offset=self.robot_offset[i][rk][None],
            robot_velocity=self.robot_velocity[i][rk][None],
            robot_signal=self.robot_signal[i][rk][None],
            robot_ids=self.robot_ids[i][rk][None],
            robot_mask=np.ones((1, int(rk.sum())), dtype=bool),
        )


#: the fields of :attr:`Command.arrays`, in order, and their indices there
COMMAND_ARRAYS = ("v", "w", "grasp", "drop", "signal", "method")
CMD_V, CMD_W, CMD_GRASP, CMD_DROP, CMD_SIGNAL, CMD_METHOD = (
    COMMAND_ARRAYS.index(f) for f in ("v", "w", "grasp", "drop", "signal", "method"))


@dataclass
class Command:
    """What each robot of the batch asks of its body for the next tick."""

    v: np.ndarray  # (B,) forward speed, m/s (negative = reverse)
    w: np.ndarray  # (B,) turn rate, rad/s
    grasp: np.ndarray  # (B,) bool: close the gripper on a puck ahead
    drop: np.ndarray  # (B,) bool: release the carried puck
    signal: np.ndarray  # (B,) displayed signal (aggression level, 0 = none)
    method: np.ndarray  # (B,) int, Method value while coordinating, NO_METHOD otherwise

    @classmethod
    def zeros(cls, n: int) -> "Command":
        return cls(v=np.zeros(n), w=np.zeros(n), grasp=np.zeros(n, dtype=bool),
                   drop=np.zeros(n, dtype=bool), signal=np.zeros(n),
                   method=np.full(n, NO_METHOD, dtype=np.int64))

    @property
    def arrays(self) -> tuple:
        """The fields as one compiled-code argument (the kernels write into them), in
        :data:`COMMAND_ARRAYS` order; index it with the ``CMD_*`` constants."""
        return tuple(getattr(self, f) for f in COMMAND_ARRAYS)

    @classmethod
    def concat(cls, parts: list["Command"]) -> "Command":
        return cls(*(np.concatenate([getattr(p, f) for p in parts])
                     for f in ("v", "w", "grasp", "drop", "signal", "method")))


@dataclass(slots=True)
class ConflictEvent:
    """One closed conflict event j of one robot: the paper's timeline, eqs. (1)-(3).

    Times are in ticks; ``dt`` converts to seconds.  ``next_start_tick`` is c_{j+1},
    or the trial's end for the robot's last event.  ``fuel`` is the fuel the robot's
    own gauge saw spent during the active interval; ``c`` is that times the fuel
    weight (0 for selectors that ignore fuel).
    """

    # (`duplicates` pairs this field list with experiments.analyze.Test's by shape alone:
    # two different records whose fields happen to line up, nothing to share)
    robot: int
    index: int
    method: Method
    other: int  # id of the robot the conflict was with, -1 if unknown
    start_tick: int
    active_end_tick: int
    next_start_tick: int
    fuel: float
    c: float
    dt: float
    ei: float = float("nan")
    reward: float = float("nan")
    q: dict[str, float] = field(default_factory=dict)
    selector: str = ""
    timeouts: int = 0  # how often the method reached its timeout within the event
    # the aligned EI (``aei``, docs/aei.md): the EI the event cost the robot met, as used
    # in the reward, and (``aei-oracle``) what the robot's own estimate was; None otherwise
    other_ei: float | None = None
    other_ei_estimate: float | None = None

    @property
    def i_active(self) -> float:
        return (self.active_end_tick - self.start_tick) * self.dt

    @property
    def i_passive(self) -> float:
        return (self.next_start_tick - self.active_end_tick) * self.dt

    def to_json(self) -> dict:
        return {
            "robot": self.robot,
            "index": self.index,
            "method": self.method.label,
            "other": self.other,
            "start_tick": self.start_tick,
            "active_end_tick": self.active_end_tick,
            "next_start_tick": self.next_start_tick,
            "start_s": round(self.start_tick * self.dt, 6),
            "i_active": self.i_active,
            "i_passive": self.i_passive,
            "fuel": self.fuel,
            "c": self.c,
            "ei": self.ei,
            "reward": self.reward,
            "q": dict(self.q),
            "selector": self.selector,
            "timeouts": self.timeouts,
            **({} if self.other_ei is None else {"other_ei": self.other_ei}),
            **({} if self.other_ei_estimate is None
               else {"other_ei_estimate": self.other_ei_estimate}),
        }

    @classmethod
    def from_json(cls, d: dict, dt: float) -> "ConflictEvent":
        return cls(robot=int(d["robot"]), index=int(d["index"]), method=Method.parse(d["method"]),
                   other=int(d.get("other", -1)), start_tick=int(d["start_tick"]),
                   active_end_tick=int(d["active_end_tick"]),
                   next_start_tick=int(d["next_start_tick"]), fuel=float(d.get("fuel", 0.0)),
                   c=float(d["c"]), dt=dt, ei=float(d["ei"]), reward=float(d["reward"]),
                   q={k: float(v) for k, v in d.get("q", {}).items()},
                   selector=str(d.get("selector", "")), timeouts=int(d.get("timeouts", 0)),
                   other_ei=_optional_float(d.get("other_ei")),
                   other_ei_estimate=_optional_float(d.get("other_ei_estimate")))


def _optional_float(x) -> float | None:
    return None if x is None else float(x)
