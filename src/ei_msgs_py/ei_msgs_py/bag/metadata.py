"""rosbag2's constants and its metadata YAML block (the ``rosbag2`` metadata record)."""

from __future__ import annotations

import json
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from mcap.well_known import MessageEncoding

MCAP_MAGIC = b"\x89MCAP0\r\n"
ROS_DISTRO = "kilted"
METADATA_VERSION = 9  # rosbag2's BagMetadata version in Jazzy and Kilted
STORAGE_IDENTIFIER = "mcap"
DEFAULT_CHUNK_SIZE = 768 * 1024  # rosbag2's MCAP default chunk size
DEFAULT_FLUSH_EVERY_S = 1.0
# ------------------------------------------------------------- rosbag2 metadata YAML

_PLAIN_SCALAR = re.compile(r"^[A-Za-z_/][A-Za-z0-9_./-]*$")
_YAML_WORDS = {"true", "false", "yes", "no", "on", "off", "null", "y", "n", "~"}


def _yaml_str(value: str) -> str:
    """A YAML scalar for ``value``: plain when unambiguous (as yaml-cpp), else quoted."""
    if value and _PLAIN_SCALAR.match(value) and value.lower() not in _YAML_WORDS:
        return value
    return json.dumps(value)  # a JSON string is a valid double-quoted YAML scalar


def _yaml_block(lines: Iterable[str], indent: int) -> list[str]:
    pad = " " * indent
    return [pad + line for line in lines]


@dataclass
class _TopicRecord:
    """What the writer knows of a topic, for the channel and the rosbag2 metadata."""

    topic: str
    type_name: str
    channel_id: int
    qos_yaml: str
    type_hash: str
    message_count: int = 0
    next_sequence: int = 1


def _topic_yaml(t: _TopicRecord) -> list[str]:
    qos = t.qos_yaml.strip() or "[]"
    return [
        "- topic_metadata:",
        f"    name: {_yaml_str(t.topic)}",
        f"    type: {_yaml_str(t.type_name)}",
        f"    serialization_format: {MessageEncoding.CDR}",
        "    offered_qos_profiles:",
        *_yaml_block(qos.splitlines(), 6),
        f"    type_description_hash: {_yaml_str(t.type_hash)}",
        f"  message_count: {t.message_count}",
    ]


def _rosbag2_metadata_yaml(*, file_name: str, topics: list[_TopicRecord],
                           start_ns: int, duration_ns: int, message_count: int,
                           custom_data: Mapping[str, str], ros_distro: str) -> str:
    """rosbag2's ``serialized_metadata``: ``YAML::Dump`` of its BagMetadata (v9)."""
    lines = [
        f"version: {METADATA_VERSION}",
        f"storage_identifier: {STORAGE_IDENTIFIER}",
        "duration:",
        f"  nanoseconds: {duration_ns}",
        "starting_time:",
        f"  nanoseconds_since_epoch: {start_ns}",
        f"message_count: {message_count}",
        "topics_with_message_count:",
    ]
    topic_lines = [line for t in topics for line in _topic_yaml(t)]
    lines += _yaml_block(topic_lines or ["[]"], 2)
    lines += [
        'compression_format: ""',
        'compression_mode: ""',
        "relative_file_paths:",
        f"  - {_yaml_str(file_name)}",
        "files:",
        f"  - path: {_yaml_str(file_name)}",
        "    starting_time:",
        f"      nanoseconds_since_epoch: {start_ns}",
        "    duration:",
        f"      nanoseconds: {duration_ns}",
        f"    message_count: {message_count}",
    ]
    if custom_data:
        lines.append("custom_data:")
        lines += [f"  {_yaml_str(k)}: {_yaml_str(v)}" for k, v in custom_data.items()]
    else:
        lines.append("custom_data: ~")
    lines.append(f"ros_distro: {_yaml_str(ros_distro)}")
    return "\n".join(lines)


