"""A trial as ROS 2 parameters: what every node of the graph is given, and how a node
reads its (config, seed) back.

``seed``, ``robots`` (group size), ``selector``, ``config`` (the whole trial config as
a JSON string, :func:`config_json`) or ``config_file`` (a TOML/YAML/JSON file), and
every config field under its dotted name (``learning.rho``, ``world.dt``, ...); see
:func:`trial_config_from_parameters`.
"""

from __future__ import annotations

import json
from dataclasses import replace

from rclpy.node import Node
from rclpy.parameter import Parameter

from ei_msgs_py.codecs import MAX_RUN_TOKEN

from ei_coordination.config import ConfigError, TrialConfig, flatten, from_mapping, load_file, to_mapping

__all__ = ["NODE_OPTIONS", "config_json", "declare_trial_parameters", "run_token_of",
           "trial_config_from_parameters", "trial_parameters"]

# Cheaper nodes: no parameter services (6 services each) and no /rosout publisher.
NODE_OPTIONS = dict(start_parameter_services=False, enable_rosout=False)

_TRIAL_PARAMETERS = (("seed", 0), ("robots", 0), ("selector", ""), ("config", ""),
                     ("config_file", ""), ("run_token", 0))


def config_json(cfg: TrialConfig) -> str:
    """The trial config as the JSON text of the ``config`` parameter (exact floats)."""
    return json.dumps(to_mapping(cfg), sort_keys=True)


def trial_parameters(cfg: TrialConfig, seed: int, run_token: int = 0) -> list[Parameter]:
    """The parameters that give a node of the graph this trial (``run_token``: the run's
    token, :mod:`ei_msgs_py.codecs.robot`; 0 for none)."""
    return [Parameter("seed", value=int(seed)), Parameter("robots", value=int(cfg.robots)),
            Parameter("selector", value=cfg.selector), Parameter("config", value=config_json(cfg)),
            Parameter("run_token", value=int(run_token))]


def run_token_of(node: Node) -> int:
    """The node's ``run_token`` parameter; ConfigError unless 0 <= token < 2**51."""
    token = node.get_parameter("run_token").value
    if not isinstance(token, int) or isinstance(token, bool) or not 0 <= token < MAX_RUN_TOKEN:
        raise ConfigError(f"parameter run_token must be an integer in [0, 2**51), got {str(token)[:40]}")
    return token


def declare_trial_parameters(node: Node) -> None:
    for name, default in _TRIAL_PARAMETERS:
        if not node.has_parameter(name):
            node.declare_parameter(name, default)


def trial_node_parameters(node: Node, extra=()) -> tuple[TrialConfig, int]:
    """Declare the trial's parameters and the node's own (``extra``: (name, default)
    pairs); the trial's (config, seed).  ConfigError when unusable."""
    declare_trial_parameters(node)
    for name, default in extra:
        node.declare_parameter(name, default)
    return trial_config_from_parameters(node)


def trial_config_from_parameters(node: Node) -> tuple[TrialConfig, int]:
    """(config, seed) from the node's parameters; raises ConfigError when unusable.

    Precedence: defaults, ``config_file``, ``config`` (JSON), then any config field given
    as a dotted parameter (``-p learning.rho:=0.5``, the names of
    :func:`~ei_coordination.config.flatten`: config fields are ROS parameters,
    docs/architecture.md), then ``robots`` and ``selector``.
    """
    p = {name: node.get_parameter(name).value for name, _ in _TRIAL_PARAMETERS}
    cfg = TrialConfig()
    if p["config_file"]:
        cfg = load_file(p["config_file"], cfg)
    if p["config"]:
        try:
            data = json.loads(p["config"])
        except json.JSONDecodeError as e:
            raise ConfigError(f"parameter config is not JSON: {e.msg}") from None
        cfg = from_mapping(data, cfg, where="parameter config")
    cfg = _apply_dotted_parameters(node, cfg)
    if p["robots"]:
        cfg = replace(cfg, robots=int(p["robots"]))
    if p["selector"]:
        cfg = replace(cfg, selector=str(p["selector"]))
    return cfg.validate(), int(p["seed"])


def _apply_dotted_parameters(node: Node, cfg: TrialConfig) -> TrialConfig:
    """Declare every config field as a parameter (default: its value so far) and apply
    the ones the node was given a different value for."""
    from rclpy.exceptions import InvalidParameterTypeException

    flat = flatten(cfg)
    changed: dict = {}
    for name, value in flat.items():
        if name in ("robots", "selector") or value == []:
            continue  # separate parameters / no type to declare an empty list with
        default = [float(v) for v in value] if isinstance(value, list) else value
        try:
            got = (node.get_parameter(name).value if node.has_parameter(name)
                   else node.declare_parameter(name, default).value)
        except InvalidParameterTypeException as e:
            raise ConfigError(f"parameter {name}: expected {type(default).__name__}: {e}") from None
        if not isinstance(got, (str, int, float, bool)):
            got = [float(v) for v in got]
        if got != default:
            section, _, key = name.rpartition(".")
            (changed.setdefault(section, {}) if section else changed)[key] = got
    return from_mapping(changed, cfg, where="parameters") if changed else cfg
