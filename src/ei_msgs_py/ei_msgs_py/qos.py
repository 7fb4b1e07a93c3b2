"""QoS profiles of the graph, defined once as plain data.

The same :class:`Qos` value gives the rclpy ``QoSProfile`` a node creates its
publisher or subscription with (:func:`to_rclpy`, imports rclpy lazily) and the
``offered_qos_profiles`` YAML the recorder writes into the bag's channel metadata
(:func:`to_bag_yaml`), so a bag says exactly what was offered.

Why these choices:

* Everything that matters for the trial is **reliable**: in lockstep a lost
  observation or command would stall a tick until the dead-robot timeout.
* ``keep_last`` with a depth of 100 for the per-tick streams: a robot has at most one
  observation outstanding in lockstep, but the recorder, the second reader of every
  stream, may lag behind by a few dozen ticks while it writes a chunk; with reliable
  keep_last a writer never blocks on a slow reader, it drops the oldest sample for it
  once the depth is exceeded, so the depth is the recorder's slack.
* Commands and telemetry are **transient_local**: the simulator and the recorder match
  a robot's writer at slightly different moments at start-up, and a late-matching
  reader still gets what the writer sent before the match (up to the depth).  The
  trial summary and the recorder's ready flag are latched the same way, depth 1.
* ``/clock`` is offered reliable; rclpy's time source subscribes best effort, depth 1,
  which is compatible (those readers get best-effort delivery).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Qos", "STREAM", "COMMAND", "TELEMETRY", "CLOCK", "LATCHED", "HOSTS", "HEARTBEAT", "to_rclpy",
           "to_bag_yaml"]


@dataclass(frozen=True)
class Qos:
    reliability: str = "reliable"  # reliable | best_effort
    durability: str = "volatile"  # volatile | transient_local
    history: str = "keep_last"  # keep_last | keep_all
    depth: int = 100

    def describe(self) -> str:
        """Short form for tables: ``reliable, volatile, keep_last 100``."""
        depth = f" {self.depth}" if self.history == "keep_last" else ""
        return f"{self.reliability}, {self.durability}, {self.history}{depth}"


STREAM = Qos()  # observations, poses, markers
COMMAND = Qos(durability="transient_local")
TELEMETRY = Qos(durability="transient_local", depth=1000)
CLOCK = Qos(depth=100)
LATCHED = Qos(durability="transient_local", depth=1)  # summary, recorder ready
HOSTS = Qos(durability="transient_local", depth=100)  # join requests of the robot hosts
HEARTBEAT = Qos(reliability="best_effort", depth=1)


def to_rclpy(q: Qos):
    """The rclpy ``QoSProfile`` of ``q``."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        reliability={"reliable": ReliabilityPolicy.RELIABLE,
                     "best_effort": ReliabilityPolicy.BEST_EFFORT}[q.reliability],
        durability={"volatile": DurabilityPolicy.VOLATILE,
                    "transient_local": DurabilityPolicy.TRANSIENT_LOCAL}[q.durability],
        history={"keep_last": HistoryPolicy.KEEP_LAST,
                 "keep_all": HistoryPolicy.KEEP_ALL}[q.history],
        depth=q.depth)


def to_bag_yaml(q: Qos) -> str:
    """The ``offered_qos_profiles`` channel metadata for one publisher offering ``q``."""
    from ei_msgs_py.bag import qos_profiles_yaml

    return qos_profiles_yaml(reliability=q.reliability, durability=q.durability,
                             history=q.history, depth=q.depth)
