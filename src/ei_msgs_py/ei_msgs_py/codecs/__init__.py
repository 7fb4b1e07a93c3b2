"""Codecs between the core's records and the CDR bytes of standard ROS 2 messages.

Why hand-written CDR instead of rclpy message objects: every byte that crosses the
graph in a trial goes through here (39 observations and 39 commands per tick, plus
poses), and the generated message classes with ``rclpy.serialization`` cost 2-120
times more per message (``scripts/bench_codecs.py``, quoted with the decision per
message in docs/codecs.md); the one message sent once per run (the summary String) is
encoded with the generated class.  The nodes publish these bytes with
``Publisher.publish(bytes)`` and subscribe with ``raw=True``; the recorder writes the
bytes it receives straight into the bag.  So nothing is ever serialized twice, and
importing this package needs neither rclpy nor any message package (only
:func:`encode_string` loads them, when called): the report and replay tools decode
bags with it.

The wire format is XCDR1 little endian (encapsulation ``00 01 00 00``), as
rmw_fastrtps writes it; alignment is relative to the byte after the encapsulation
header, padding bytes are zero.  ``tests/test_codecs.py`` checks every encoder against
rclpy's own (de)serialization and against ``mcap_ros2``'s decoder.

Float64 values cross bit-exactly (they are copied as IEEE-754 bytes, never formatted),
which is what makes a lockstep ROS run reproduce the headless run exactly.

The modules: :mod:`.robot` (the project's own layouts of observation, command and
telemetry, documented field by field), :mod:`.standard` (Clock, String, PoseArray,
MarkerArray, Float64MultiArray), :mod:`.cdr` (the primitives), :mod:`.msgdefs` (the
``ros2msg`` definitions a bag's schemas carry).
"""

from ei_msgs_py.codecs.cdr import (
    Cdr,
    CdrReader,
    CodecError,
    dt_ns,
    header_stamp_ns,
    marker_array_stamp_ns,
    stamp_to_tick,
    tick_to_ns,
)
from ei_msgs_py.codecs.robot import (
    BAG_FIELDS,
    FINAL_FLAG,
    OBSERVATION_LABEL,
    OBS_FIELDS,
    MAX_RUN_TOKEN,
    OBS_DATA_OFFSET,
    OBS_FUEL,
    OBS_ROBOT_ID,
    OBS_TICK,
    TELEMETRY_LABEL,
    TELEMETRY_PREAMBLE,
    FINAL_TELEMETRY_PREAMBLE,
    Telemetry,
    TwistCommand,
    decode_command,
    decode_observation,
    decode_telemetry,
    encode_command,
    encode_observations,
    encode_telemetry,
    observation_tick,
    observation_token,
    observation_values,
    values_flags,
    telemetry_tick,
)
from ei_msgs_py.codecs.standard import (
    CYLINDER,
    DEAD_COLOR,
    FORAGING_RGBA,
    method_rgba,
    SPHERE_LIST,
    arena_markers,
    decode_clock,
    decode_float64_array,
    decode_pose_array,
    decode_string,
    encode_clock,
    encode_float64_array,
    encode_marker_array,
    encode_pose_array,
    encode_string,
    robot_markers,
)

__all__ = [
    "CYLINDER",
    "Cdr",
    "CdrReader",
    "CodecError",
    "DEAD_COLOR",
    "FINAL_FLAG",
    "FORAGING_RGBA",
    "method_rgba",
    "OBSERVATION_LABEL",
    "OBS_FIELDS",
    "BAG_FIELDS",
    "MAX_RUN_TOKEN",
    "OBS_DATA_OFFSET",
    "OBS_FUEL",
    "OBS_ROBOT_ID",
    "OBS_TICK",
    "SPHERE_LIST",
    "TELEMETRY_LABEL",
    "TELEMETRY_PREAMBLE",
    "FINAL_TELEMETRY_PREAMBLE",
    "Telemetry",
    "TwistCommand",
    "arena_markers",
    "decode_clock",
    "decode_command",
    "decode_float64_array",
    "decode_observation",
    "decode_pose_array",
    "decode_string",
    "decode_telemetry",
    "dt_ns",
    "encode_clock",
    "encode_command",
    "encode_float64_array",
    "encode_marker_array",
    "encode_observations",
    "encode_pose_array",
    "encode_string",
    "encode_telemetry",
    "header_stamp_ns",
    "marker_array_stamp_ns",
    "observation_tick",
    "observation_token",
    "observation_values",
    "values_flags",
    "robot_markers",
    "stamp_to_tick",
    "telemetry_tick",
    "tick_to_ns",
]
