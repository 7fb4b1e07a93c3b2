"""The named fields of a robot's observation and telemetry, as message paths a tool can
plot (Foxglove's Plot panel, PlotJuggler): both are ``std_msgs/Float64MultiArray``, so a
field is ``/robot_<i>/observation.data[<index>]``.  The indices are the layout's
(:mod:`ei_msgs_py.codecs.robot`); the MultiArrayLayout labels name the layout version
and, for telemetry, the event table's columns.

``python -m ei_msgs_py.fields [ROBOT]`` prints the table (docs/replay.md shows it).
"""

from __future__ import annotations

import sys

from ei_msgs_py import topics
from ei_msgs_py.codecs import robot as layout

__all__ = ["OBSERVATION_FIELDS", "TELEMETRY_FIELDS", "observation_path", "telemetry_path", "table"]

#: the observation's fixed fields: name -> index into ``data`` (then the variable blocks)
OBSERVATION_FIELDS: dict[str, int] = {
    "tick": layout.OBS_TICK, "flags": layout.OBS_FLAGS, "robot_id": layout.OBS_ROBOT_ID,
    "pucks_seen": layout.OBS_K, "robots_seen": layout.OBS_L,
    "x": layout.OBS_POSE, "y": layout.OBS_POSE + 1, "theta": layout.OBS_POSE + 2,
    "vx": layout.OBS_VELOCITY, "vy": layout.OBS_VELOCITY + 1, "omega": layout.OBS_VELOCITY + 2,
    "fuel": layout.OBS_FUEL, "carrying": layout.OBS_CARRYING,
    "home_dx": layout.OBS_HOME, "home_dy": layout.OBS_HOME + 1,
}
#: telemetry's preamble, then the first event's columns (index in ``data``)
TELEMETRY_FIELDS: dict[str, int] = {
    "tick": 0, "flags": 1, "robot_id": 2, "events": 3, "events_total": 4,
    **{f"event0.{c}": layout.TELEMETRY_PREAMBLE + k for k, c in enumerate(layout.EVENT_COLUMNS)},
}


def observation_path(robot: int, field: str) -> str:
    return f"{topics.observation(robot)}.data[{OBSERVATION_FIELDS[field]}]"


def telemetry_path(robot: int, field: str) -> str:
    return f"{topics.telemetry(robot)}.data[{TELEMETRY_FIELDS[field]}]"


def table(robot: int = 0) -> str:
    """The Markdown table of every named field's message path."""
    rows = ["| message | field | message path |", "|---|---|---|"]
    rows += [f"| observation | {f} | `{observation_path(robot, f)}` |" for f in OBSERVATION_FIELDS]
    rows += [f"| telemetry | {f} | `{telemetry_path(robot, f)}` |" for f in TELEMETRY_FIELDS]
    return "\n".join(rows)


if __name__ == "__main__":
    print(table(int(sys.argv[1]) if len(sys.argv) > 1 else 0))
