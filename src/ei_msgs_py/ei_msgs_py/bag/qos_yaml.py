"""rosbag2's ``offered_qos_profiles`` YAML of a channel: the QoS of the publishers a topic was
recorded from (what ``ros2 bag play`` offers again)."""

from __future__ import annotations

from dataclasses import dataclass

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

    def yaml_lines(self) -> list[str]:
        """This profile as one item of a YAML block sequence, in yaml-cpp's layout."""
        def duration(key: str, value: tuple[int, int]) -> list[str]:
            return [f"  {key}:", f"    sec: {value[0]}", f"    nsec: {value[1]}"]
        return [
            f"- history: {self.history}",
            f"  depth: {self.depth}",
            f"  reliability: {self.reliability}",
            f"  durability: {self.durability}",
            *duration("deadline", self.deadline),
            *duration("lifespan", self.lifespan),
            f"  liveliness: {self.liveliness}",
            *duration("liveliness_lease_duration", self.liveliness_lease_duration),
            "  avoid_ros_namespace_conventions: false",
        ]


def offered_qos_profiles_yaml(*profiles: QosProfile) -> str:
    """The ``offered_qos_profiles`` channel metadata for the given publishers' offers.

    Same text as rosbag2's ``serialize_rclcpp_qos_vector`` (``YAML::Dump`` of a sequence:
    block style, no trailing newline); an empty list is ``[]``.
    """
    if not profiles:
        return "[]"
    return "\n".join(line for p in profiles for line in p.yaml_lines())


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
    import yaml  # lazy: only writers need it

    try:
        value = yaml.safe_load(text) if text else []
    except yaml.YAMLError as exc:
        raise ValueError(f"offered_qos_profiles is not valid YAML: {exc}") from None
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise ValueError("offered_qos_profiles must be a YAML sequence of profile mappings, "
                         f"e.g. qos_profiles_yaml(); got {text[:60]!r}")


