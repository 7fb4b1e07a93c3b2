"""rosbag2's ``offered_qos_profiles`` YAML of a channel: the QoS of the publishers a topic was
recorded from (what ``ros2 bag play`` offers again)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import yaml

# --------------------------------------------------------------------------- QoS YAML

_RELIABILITY = ("reliable", "best_effort", "system_default")
_DURABILITY = ("volatile", "transient_local", "system_default")
_HISTORY = ("keep_last", "keep_all", "system_default")
_LIVELINESS = ("automatic", "manual_by_topic", "system_default")
# RMW_DURATION_INFINITE, as rosbag2 records the deadline/lifespan/lease of a default offer.
_INFINITE = (9223372036, 854775807)


def _check_choice(name: str, value: str, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ValueError(f"QoS {name} must be one of {', '.join(choices)}; got {value!r}")


@dataclass(frozen=True)
class QosProfile:
    """One publisher's offered QoS, in the policy names rosbag2 writes (metadata v9)."""

    reliability: str = "reliable"
    durability: str = "volatile"
    history: str = "keep_last"
    depth: int = 10
    liveliness: str = "automatic"
    deadline: tuple[int, int] = _INFINITE
    lifespan: tuple[int, int] = _INFINITE
    liveliness_lease_duration: tuple[int, int] = _INFINITE

    def __post_init__(self) -> None:
        _check_choice("reliability", self.reliability, _RELIABILITY)
        _check_choice("durability", self.durability, _DURABILITY)
        _check_choice("history", self.history, _HISTORY)
        _check_choice("liveliness", self.liveliness, _LIVELINESS)
        if isinstance(self.depth, bool) or not isinstance(self.depth, int) or self.depth < 0:
            raise ValueError(f"QoS depth must be a non-negative int; got {self.depth!r}")

    def as_dict(self) -> dict[str, Any]:
        """This profile as rosbag2's YAML mapping (v9 keys, yaml-cpp's key order)."""
        def duration(value: tuple[int, int]) -> dict[str, int]:
            return {"sec": int(value[0]), "nsec": int(value[1])}
        return {
            "history": self.history,
            "depth": self.depth,
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": duration(self.deadline),
            "lifespan": duration(self.lifespan),
            "liveliness": self.liveliness,
            "liveliness_lease_duration": duration(self.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": False,
        }


def dump_yaml(value: Any) -> str:
    """``value`` as block-style YAML, PyYAML's safe dumper, keys in the given order.

    As yaml-cpp's ``YAML::Dump`` (what rosbag2 writes): no trailing newline, no line
    folding of long scalars; strings that would read back as another type ("true",
    "7", "") are quoted by the dumper, so every value keeps its type.
    """
    text = yaml.safe_dump(value, default_flow_style=False, sort_keys=False,
                          allow_unicode=True, width=1 << 30)
    return text[:-1] if text.endswith("\n") else text


def offered_qos_profiles_yaml(*profiles: QosProfile) -> str:
    """The ``offered_qos_profiles`` channel metadata for the given publishers' offers.

    The layout of rosbag2's ``serialize_rclcpp_qos_vector`` (``YAML::Dump`` of a
    sequence: block style, no trailing newline); an empty list is ``[]``.
    """
    return dump_yaml([p.as_dict() for p in profiles])


def qos_profiles_yaml(reliability: str = "reliable", durability: str = "volatile",
                      history: str = "keep_last", depth: int = 10) -> str:
    """``offered_qos_profiles`` for a topic with one publisher, from the simple fields."""
    return offered_qos_profiles_yaml(QosProfile(reliability=reliability,
                                                durability=durability,
                                                history=history, depth=depth))


_DEFAULT_QOS_YAML = qos_profiles_yaml()
"""The offer assumed for a topic added without QoS: reliable, volatile, keep_last 10."""


def _validate_qos_yaml(text: str) -> None:
    """Reject QoS metadata that rosbag2 could not parse back as a list of profiles."""
    try:
        value = yaml.safe_load(text) if text else []
    except yaml.YAMLError as exc:
        raise ValueError(f"offered_qos_profiles is not valid YAML: {exc}") from None
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise ValueError("offered_qos_profiles must be a YAML sequence of profile mappings, "
                         f"e.g. qos_profiles_yaml(); got {text[:60]!r}")


