"""Every topic of a run: its name, message type, QoS, publisher, subscribers and rate.

The one place topic names are spelled.  Nodes, the recorder, the tests and the topic
table in docs/ros.md (``python -m ei_msgs_py.topics`` prints it) all read this.

Per robot i (``/robot_<i>/...``): the simulator publishes robot i's own observation
and nothing else goes to robot i; robot i publishes its command and telemetry.  No
robot subscribes to another robot's topics (the paper's no-communication assumption;
``tests/test_ros_graph.py`` checks the live graph).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass

from ei_msgs_py.qos import CLOCK as CLOCK_QOS
from ei_msgs_py.qos import COMMAND as COMMAND_QOS
from ei_msgs_py.qos import LATCHED, STREAM, TELEMETRY as TELEMETRY_QOS, Qos

__all__ = ["CLOCK", "ROBOT_POSES", "PUCK_POSES", "MARKERS", "SUMMARY", "DIAGNOSTICS", "DEAD_TELEMETRY", "RECORDER_READY",
           "RECORDER_PROGRESS",
           "FRAME", "TopicSpec", "observation", "command", "telemetry", "robot_frame",
           "run_topics", "log_time_function", "message_class", "table_markdown"]

# types
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"
ARRAY_TYPE = "std_msgs/msg/Float64MultiArray"
TWIST_TYPE = "geometry_msgs/msg/TwistStamped"
POSES_TYPE = "geometry_msgs/msg/PoseArray"
MARKERS_TYPE = "visualization_msgs/msg/MarkerArray"
STRING_TYPE = "std_msgs/msg/String"

# names
CLOCK = "/clock"
ROBOT_POSES = "/world/robots"
PUCK_POSES = "/world/pucks"
MARKERS = "/world/markers"
SUMMARY = "/trial/summary"
DIAGNOSTICS = "/trial/diagnostics"  # what the graph dropped, lost, declared dead (JSON)
#: the simulator's copy of the events it received from robots it declared dead: a killed
#: robot's last telemetry can reach the simulator and not the recorder, and a dead writer
#: repairs nothing, so the simulator (alive) publishes them again for the bag
DEAD_TELEMETRY = "/trial/dead_telemetry"
RECORDER_READY = "/recorder/ready"  # the recorder's own handshake; not recorded
RECORDER_PROGRESS = "/recorder/progress"  # sim time recorded so far (lockstep back-pressure)
# robots on several hosts (docs/hosts.md; the protocol: ei_sim.hosts); not recorded
TRIAL_CONFIG = "/trial/config"  # the simulator's host: the trial and its answers to joins
TRIAL_JOIN = "/trial/join"  # a robot host: which robots it runs, its version
TRIAL_HEARTBEAT = "/trial/heartbeat"  # the simulator's host, twice a second: still there
PROGRESS_EVERY = 10  # ticks between two progress messages
FRAME = "world"

# node names
SIM_NODE = "ei_sim"
TRIAL_HOST_NODE = "ei_trial_host"
RECORDER_NODE = "ei_recorder"


def robot_node_name(i: int) -> str:
    return f"robot_{i}"


def observation(i: int) -> str:
    return f"/robot_{i}/observation"


def command(i: int) -> str:
    return f"/robot_{i}/command"


def telemetry(i: int) -> str:
    return f"/robot_{i}/telemetry"


def robot_frame(i: int) -> str:
    return f"robot_{i}/base_link"


@dataclass(frozen=True)
class TopicSpec:
    name: str
    type_name: str
    qos: Qos
    publisher: str
    subscribers: str
    rate: str


def run_topics(n_robots: int, marker_every: int = 5) -> list[TopicSpec]:
    """Every recorded topic of a run of ``n_robots`` robots, in a stable order."""
    per_marker = (f"every {marker_every} ticks ({marker_every * 0.1:g} s sim at dt 0.1), and the "
                  "final tick" if marker_every != 1 else "every tick")
    out = [
        TopicSpec(CLOCK, CLOCK_TYPE, CLOCK_QOS, SIM_NODE, "robots (use_sim_time), recorder",
                  "every tick"),
        TopicSpec(ROBOT_POSES, POSES_TYPE, STREAM, SIM_NODE, "recorder, Foxglove", "every tick"),
        TopicSpec(PUCK_POSES, POSES_TYPE, STREAM, SIM_NODE, "recorder, Foxglove", "every tick"),
        TopicSpec(MARKERS, MARKERS_TYPE, STREAM, SIM_NODE, "recorder, Foxglove", per_marker),
        TopicSpec(SUMMARY, STRING_TYPE, LATCHED, SIM_NODE, "recorder (latched: late joiners get it)",
                  "once, at the end"),
        TopicSpec(DEAD_TELEMETRY, ARRAY_TYPE, TELEMETRY_QOS, SIM_NODE, "recorder",
                  "at the end, one message per robot declared dead: every event the simulator "
                  "received from it (a killed writer cannot repair what the recorder missed)"),
        TopicSpec(DIAGNOSTICS, STRING_TYPE, LATCHED, SIM_NODE, "recorder (latched)",
                  "once, at the end, before the summary: messages dropped per topic, late "
                  "commands, robots declared dead"),
    ]
    for i in range(n_robots):
        out += [
            TopicSpec(observation(i), ARRAY_TYPE, STREAM, SIM_NODE, f"robot_{i}, recorder",
                      "every tick, and once flagged final"),
            TopicSpec(command(i), TWIST_TYPE, COMMAND_QOS, robot_node_name(i), "ei_sim, recorder",
                      "one per observation"),
            TopicSpec(telemetry(i), ARRAY_TYPE, TELEMETRY_QOS, robot_node_name(i),
                      "ei_sim, recorder", "when conflict events close, and once at the end"),
        ]
    return out


def log_time_function(spec: TopicSpec, period_ns: int):
    """How a message of ``spec`` gives its log time (sim time, ns): a function of its CDR
    bytes, or None (then the latest sim time seen): header stamps; the tick of an
    observation or telemetry message; None for the summary and the other strings.  The
    recorder logs the bag with it and the live server (``--foxglove``) the WebSocket, so
    both carry the same times."""
    from ei_msgs_py import codecs

    if spec.name == SUMMARY:
        return None
    if spec.type_name == MARKERS_TYPE:
        return codecs.marker_array_stamp_ns
    if spec.type_name in (CLOCK_TYPE, TWIST_TYPE, POSES_TYPE):
        return codecs.header_stamp_ns
    if spec.name.endswith("/observation"):
        return lambda data: codecs.observation_tick(data) * period_ns
    if spec.name.endswith("/telemetry"):
        return lambda data: codecs.telemetry_tick(data) * period_ns
    return None


def message_class(type_name: str):
    """The rclpy message class of ``pkg/msg/Type`` (imports the message package)."""
    pkg, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def table_markdown(n_robots_label: str = "i") -> str:
    """The topic table of docs/ros.md."""
    rows = ["| topic | type | QoS | publisher | subscribers | rate |",
            "| --- | --- | --- | --- | --- | --- |"]
    for t in run_topics(1):
        name = t.name.replace("robot_0", f"robot_<{n_robots_label}>")
        pub = t.publisher.replace("robot_0", f"robot_<{n_robots_label}>")
        sub = t.subscribers.replace("robot_0", f"robot_<{n_robots_label}>")
        rows.append(f"| `{name}` | `{t.type_name}` | {t.qos.describe()} | {pub} | {sub} | {t.rate} |")
    rows.append(f"| `{RECORDER_READY}` | `{STRING_TYPE}` | {LATCHED.describe()} | {RECORDER_NODE} "
                "| ei_sim | once, when all its subscriptions matched (not recorded) |")
    rows.append(f"| `{RECORDER_PROGRESS}` | `{CLOCK_TYPE}` | {LATCHED.describe()} | {RECORDER_NODE} "
                f"| ei_sim | every {PROGRESS_EVERY} ticks recorded: the sim time written so far "
                "(not recorded) |")
    return "\n".join(rows)


if __name__ == "__main__":
    print(table_markdown())
