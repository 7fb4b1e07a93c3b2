"""rosbag2's constants and its metadata YAML block (the ``rosbag2`` metadata record)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import yaml
from mcap.well_known import MessageEncoding

from ei_msgs_py.bag.qos_yaml import dump_yaml

MCAP_MAGIC = b"\x89MCAP0\r\n"
ROS_DISTRO = "kilted"
METADATA_VERSION = 9  # rosbag2's BagMetadata version in Jazzy and Kilted
STORAGE_IDENTIFIER = "mcap"
DEFAULT_CHUNK_SIZE = 768 * 1024  # rosbag2's MCAP default chunk size
DEFAULT_FLUSH_EVERY_S = 1.0
# ------------------------------------------------------------- rosbag2 metadata YAML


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


def _topic_yaml(t: _TopicRecord) -> dict[str, Any]:
    """One item of ``topics_with_message_count``; the offered QoS nested as a sequence of
    mappings (metadata v9), not as a string."""
    qos = yaml.safe_load(t.qos_yaml) if t.qos_yaml.strip() else []
    return {
        "topic_metadata": {
            "name": t.topic,
            "type": t.type_name,
            "serialization_format": str(MessageEncoding.CDR),
            "offered_qos_profiles": qos if qos is not None else [],
            "type_description_hash": t.type_hash,
        },
        "message_count": int(t.message_count),
    }


def _rosbag2_metadata_yaml(*, file_name: str, topics: list[_TopicRecord],
                           start_ns: int, duration_ns: int, message_count: int,
                           custom_data: Mapping[str, str], ros_distro: str) -> str:
    """rosbag2's ``serialized_metadata``: its BagMetadata (v9) as YAML.

    The keys, nesting and value types of rosbag2's ``YAML::Dump`` (ints as ints,
    strings as strings -- quoted by the dumper where they would read as something else;
    no custom data is a null, as yaml-cpp writes an empty map), dumped by PyYAML.
    """
    meta: dict[str, Any] = {
        "version": METADATA_VERSION,
        "storage_identifier": STORAGE_IDENTIFIER,
        "duration": {"nanoseconds": int(duration_ns)},
        "starting_time": {"nanoseconds_since_epoch": int(start_ns)},
        "message_count": int(message_count),
        "topics_with_message_count": [_topic_yaml(t) for t in topics],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [{
            "path": file_name,
            "starting_time": {"nanoseconds_since_epoch": int(start_ns)},
            "duration": {"nanoseconds": int(duration_ns)},
            "message_count": int(message_count),
        }],
        "custom_data": {str(k): str(v) for k, v in custom_data.items()} or None,
        "ros_distro": ros_distro,
    }
    return dump_yaml(meta)
