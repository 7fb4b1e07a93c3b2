"""Flags shared by the commands that run a trial (``sim``, ``launch``, ``acim-train``)."""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace

from ei_coordination.config import (
    DENSITY_FIELDS,
    WORLDS,
    ConfigError,
    TrialConfig,
    at_density,
    from_mapping,
    load_file,
    parse_density,
    selector_names,
    world_config,
)


def add_trial_arguments(p: argparse.ArgumentParser, *, default_robots: int = 5,
                        default_duration: float | None = None) -> None:
    p.add_argument("--robots", type=int, default=None, metavar="N",
                   help=f"group size (default {default_robots})")
    p.add_argument("--selector", default=None, metavar="NAME",
                   help=f"coordination-method selector: {', '.join(selector_names())}, or a fixed "
                        "mix of methods, mix:METHOD=P,... (e.g. mix:repel=0.9,noise=0.1) (default repel)")
    p.add_argument("--cost", default=None, metavar="SCENARIO",
                   help="fuel-cost scenario: none, known, unknown (default none)")
    p.add_argument("--duration", type=float, default=None, metavar="SECONDS",
                   help="simulated trial length in seconds (default 1200)")
    p.add_argument("--seed", type=seed, default=0, help="trial seed, an integer in [0, 2**63) (default 0)")
    p.add_argument("--world", default="teambots", metavar="NAME",
                   help=f"named world whose defaults the trial starts from: {', '.join(WORLDS)} "
                        "(default teambots; docs/world.md)")
    p.add_argument("--config", default=None, metavar="FILE",
                   help="TOML/YAML/JSON config file (sections world, cost, robot, learning, acim, trial)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override one config field, e.g. --set learning.rho=0.5 (repeatable)")
    p.add_argument("--density", default=None, metavar="paper|ROBOTS_PER_M2",
                   help="size the world for --robots at this density: the arena, the pucks "
                        "(40 per 39 robots) and one home per 5 x 5 m tile; 'paper' is 39 robots "
                        "in 5 x 5 m (docs/scale.md)")
    p.set_defaults(_default_robots=default_robots, _default_duration=default_duration)


def _parse_value(text: str):
    import tomllib

    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # a bare string
    except ValueError as e:  # a number beyond the parser's limits (4300 digits)
        raise ConfigError(f"--set: {text[:40]!r}... is not a number this parser takes: "
                          f"{str(e).splitlines()[0][:80]}") from None


def config_from_args(args: argparse.Namespace) -> TrialConfig:
    """The world's defaults, then the config file, then --set overrides, then the explicit
    flags."""
    cfg = world_config(getattr(args, "world", "teambots"), TrialConfig(robots=args._default_robots))
    if args._default_duration is not None:
        cfg = replace(cfg, duration_s=args._default_duration)
    if args.config:
        cfg = load_file(args.config, cfg)
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--set expects SECTION.KEY=VALUE, got {item!r}")
        section, dot, field_ = key.partition(".")
        data = {section: {field_: _parse_value(value)}} if dot else {key: _parse_value(value)}
        cfg = from_mapping(data, cfg, where="--set")
    flags = {"robots": args.robots, "selector": args.selector, "duration_s": args.duration}
    cfg = replace(cfg, **{k: v for k, v in flags.items() if v is not None})
    if args.cost is not None:
        cfg = replace(cfg, cost=replace(cfg.cost, scenario=args.cost))
    density = getattr(args, "density", None)
    if density is not None:
        sized = [item.partition("=")[0] for item in args.set
                 if item.partition("=")[0] in DENSITY_FIELDS]
        if sized:
            raise ConfigError(f"--density sizes the world itself; it cannot be combined with "
                              f"--set {sized[0]}")
        sized_cfg = at_density(cfg, parse_density(density))
        print(f"ei-forage: --density {density}: {describe_world(sized_cfg)}", file=sys.stderr)
        return sized_cfg
    return cfg.validate()


def describe_world(cfg) -> str:
    """One line on the world a trial runs in: arena, pucks, homes."""
    w = cfg.world
    homes = w.homes()
    where = ", ".join(f"({x:.2f}, {y:.2f})" for x, y in homes[:4]) + (", ..." if len(homes) > 4 else "")
    return (f"{cfg.robots} robots in a {w.arena_size:.3g} m x {w.arena_size:.3g} m arena, "
            f"{w.stationary_pucks + w.moving_pucks} pucks ({w.stationary_pucks} stationary, "
            f"{w.moving_pucks} moving), {len(homes)} home{'s' if len(homes) != 1 else ''} "
            f"(radius {w.home_radius:g} m) at {where} m")



def seed(text: str) -> int:
    """argparse type: a seed, an integer in [0, 2**63) (what ``SeedSequence`` and the ROS
    parameters take)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a seed (an integer), got {text[:40]!r}") from None
    if not 0 <= v < 2 ** 63:
        raise argparse.ArgumentTypeError(f"a seed must be in [0, 2**63), got {text[:40]}")
    return v


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return v


def number(what: str, *, allow_zero: bool = False):
    """argparse type: a finite float > 0 (>= 0 with ``allow_zero``); ``what`` says in the
    one-line error what was expected (NaN and infinity are refused)."""
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if not (v >= 0 if allow_zero else v > 0) or v == float("inf"):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return v
    return parse


def progress_bar(total: int, desc: str, enabled: bool | None = None, unit: str = "tick"):
    """A tqdm bar on stderr (shown when stderr is a terminal, unless forced)."""
    from tqdm import tqdm

    show = sys.stderr.isatty() if enabled is None else enabled
    return tqdm(total=total, desc=desc, unit=unit, disable=not show, file=sys.stderr,
                mininterval=0.5, leave=False)
