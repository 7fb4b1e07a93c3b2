"""Sweep specifications: a declarative batch of trials, parsed and checked up front.

A sweep is a file (TOML or YAML) naming lists of group sizes, selectors and cost
scenarios, the replicate seeds, the trial length and checkpoints, and config
overrides.  Its trials are the cartesian product of those lists (optionally several
products, one per ``[[grid]]`` block, so that one file can hold all three panels of
Figure 2 with their own selector sets) times the seed list.

Everything that can be wrong with a sweep is found here, before any trial runs: an
unknown key, an empty or duplicated list, a selector or scenario that does not exist,
a negative trial count, a group that does not fit in the arena.  A sweep that dies
after an hour because point 17 of 36 had a typo wastes the hour; so every point's
:class:`TrialConfig` is built and validated at parse time.

Seeds are the replicate axis and are *the same list for every point*: seed ``s`` gives
the same start poses whatever the selector (common random numbers), so differences
between selectors at one group size are not partly differences in luck of placement.

The identity of one trial (for ``--resume``) is ``(robots, selector, cost, seed,
config_hash)``, where ``config_hash`` covers everything else the trial depends on:
every other config field (overrides, duration, checkpoints, the project defaults) and,
for the ACIM selectors only, the thresholds table they use - see :func:`config_hash`.
The table is loaded here, once, and the sweep ships this very table to every worker,
so a thresholds file rewritten mid-sweep (``acim-train``) cannot mix two tables in
one sweep, and remote Dask workers need no copy of the file.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

from ei_coordination.config import (
    DENSITY_FIELDS,
    HASH_NEUTRAL,
    ConfigError,
    TrialConfig,
    at_density,
    excerpt,
    flatten,
    from_mapping,
    load_file,
    parse_density,
    parse_yaml,
    read_bounded_text,
    selector_names,
    unknown_selector,
    world_config,
)
from ei_coordination.methods import registry as method_registry
from ei_coordination.selectors import registry as selector_registry
from ei_msgs_py.records import BUILTIN_METHODS, Method

#: Cost scenarios a spec may list (the values of ``cost.scenario``).
COST_SCENARIOS = ("none", "known", "unknown")

#: Keys allowed at the top level of a spec, and in a ``[[grid]]`` block.
GRID_KEYS = ("robots", "selectors", "costs")
TOP_KEYS = ("name", "description", *GRID_KEYS, "trials", "seed_base", "seeds", "duration_s",
            "checkpoints_s", "world", "config_file", "config", "vary", "variants", "grid", "density")

#: Config fields a sweep sets itself; a ``[config]`` table may not set them.
_RESERVED = {"robots": "list group sizes in 'robots'", "selector": "list them in 'selectors'",
             "duration_s": "use the top-level 'duration_s'",
             "checkpoints_s": "use the top-level 'checkpoints_s'"}

PRESET_PACKAGE = "ei_sim"
PRESET_DIR = "presets"


class SpecError(ConfigError):
    """A sweep spec that cannot be run; the message is one line for the user."""


@dataclass(frozen=True, order=True)
class Point:
    """One point of Figure 2: a cost scenario, a selector and a group size."""

    cost: str
    selector: str
    robots: int

    @property
    def label(self) -> str:
        return f"{self.cost}/{self.selector}/{self.robots}"


@dataclass(frozen=True)
class Trial:
    """One trial to run: a fully built config and a seed (picklable, so it can travel
    to a worker process or a Dask worker unchanged).  ``config_hash`` is this trial's:
    ACIM trials' hashes include the thresholds digest."""

    cfg: TrialConfig
    seed: int
    config_hash: str

    @property
    def point(self) -> Point:
        return Point(self.cfg.cost.scenario, self.cfg.selector, self.cfg.robots)

    @property
    def key(self) -> tuple[str, str, str, str, str]:
        return trial_key(self.cfg.robots, self.cfg.selector, self.cfg.cost.scenario, self.seed,
                         self.config_hash)


def trial_key(robots: int | str, selector: str, cost: str, seed: int | str,
              config_hash: str) -> tuple[str, str, str, str, str]:
    """The row identity, as strings, so that keys built from a config and keys read
    back from the CSV compare equal."""
    return (str(int(robots)), str(selector), str(cost), str(int(seed)), str(config_hash))


@dataclass(frozen=True)
class SweepSpec:
    """A parsed, validated sweep.

    ``base`` is the trial config shared by every point (defaults, ``config_file``,
    ``[config]`` overrides, duration and checkpoints); a point only changes robots,
    selector and cost scenario.
    """

    name: str
    description: str
    points: tuple[Point, ...]
    seeds: tuple[int, ...]
    base: TrialConfig
    source: str  # the path, or "preset:NAME"
    text: str  # the spec file as read, saved beside the results
    fmt: str  # "toml" or "yaml"
    config_hash: str = field(default="")  # of every trial that does not use ACIM
    acim_hash: str = field(default="")  # of ACIM trials: also covers the thresholds table
    thresholds: object | None = field(default=None, compare=False, repr=False)
    thresholds_digest: str = ""
    #: the ``[vary]`` axis: every combination of the listed config values, each a base
    #: config of its own (with its own hashes); empty: ``base`` alone
    variants: tuple["Variant", ...] = ()
    #: ``density = "paper"`` (or robots per m^2): each group size gets its own world at it
    density: float | None = None

    @property
    def duration_s(self) -> float:
        return self.base.duration_s

    @property
    def checkpoints_s(self) -> tuple[float, ...]:
        return self.base.checkpoints_s

    @property
    def selectors(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(p.selector for p in self.points))

    @property
    def all_variants(self) -> tuple["Variant", ...]:
        """The ``[vary]`` variants, or the base config as the only one."""
        return self.variants or (Variant({}, self.base, self.config_hash, self.acim_hash),)

    @property
    def hashes(self) -> set[str]:
        """Every config hash a trial of this spec can carry."""
        return {v.hash_for(p.selector) for v in self.all_variants for p in self.points}

    def config_for(self, point: Point, base: TrialConfig | None = None) -> TrialConfig:
        b = self.base if base is None else base
        cfg = replace(b, robots=point.robots, selector=point.selector,
                      cost=replace(b.cost, scenario=point.cost))
        return cfg if self.density is None else at_density(cfg, self.density)

    def trials(self) -> list[Trial]:
        """Every trial, in spec order: variants, then points as listed, then seeds."""
        return [Trial(self.config_for(p, v.base), s, v.hash_for(p.selector))
                for v in self.all_variants for p in self.points for s in self.seeds]

    def __len__(self) -> int:
        return len(self.all_variants) * len(self.points) * len(self.seeds)


@dataclass(frozen=True)
class Variant:
    """One combination of a sweep's ``[vary]`` values: the dotted fields it sets, and
    the base config (and hashes) of its trials."""

    values: dict[str, Any]
    base: TrialConfig
    config_hash: str
    acim_hash: str

    def hash_for(self, selector: str) -> str:
        return self.acim_hash if uses_thresholds(selector) else self.config_hash

    @property
    def label(self) -> str:
        return _values_label(self.values) or "base"


def _values_label(values: dict[str, Any]) -> str:
    return ", ".join(f"{k}={_show(v)}" for k, v in values.items())


def _show(v: Any) -> str:
    return "[" + ",".join(_show(x) for x in v) + "]" if isinstance(v, (list, tuple)) else f"{v:g}" if isinstance(v, float) else str(v)


# ------------------------------------------------------------------------ hashing


def uses_thresholds(selector: str) -> bool:
    """Whether the selector reads a data file before its trials (ACIM's thresholds)."""
    spec = selector_registry.get(selector)
    return spec is not None and spec.load is not None


def config_hash(cfg: TrialConfig, thresholds_digest: str = "", density: float | None = None) -> str:
    """Short sha256 of every config field except the grid axes (robots, selector,
    cost scenario; with a ``density``, the world's size, pucks and homes, which follow the
    group size, give way to the density), plus the ACIM thresholds' digest for ACIM trials, plus the methods
    plugins added (``EI_FORAGING_PLUGINS``), if any: they are choices of the learners.

    Two rows with the same key but a different hash come from different settings
    (another override, trial length, a changed project default, retrained ACIM
    thresholds); ``--resume`` refuses to mix them in one table rather than silently
    averaging them together.
    """
    flat: dict[str, Any] = flatten(cfg)
    for k in ("robots", "selector", "cost.scenario"):
        flat.pop(k, None)
    for k, neutral in HASH_NEUTRAL.items():  # a field added since, at its old behaviour
        if flat.get(k) == neutral:
            flat.pop(k)
    if density is not None:  # the arena, pucks and homes follow the group size
        for k in DENSITY_FIELDS:
            flat.pop(k, None)
        flat["density"] = density
    if thresholds_digest:
        flat["acim.thresholds_digest"] = thresholds_digest
    method_registry.load()
    plugin_methods = [m.label for m in Method][len(BUILTIN_METHODS):]
    if plugin_methods:  # a plugin's method enlarges the learners' action set
        flat["methods.plugins"] = plugin_methods
    text = json.dumps(flat, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def load_acim_thresholds(cfg: TrialConfig, selector: str = "acim") -> tuple[object, str]:
    """(table, digest) of the thresholds an ACIM trial of ``cfg`` uses (the selector's
    registered ``load`` and ``digest``): the digest covers what changes a trial, both
    variants' bounds and methods, and not the file's provenance notes."""
    spec = selector_registry.get(selector)
    table = spec.load(cfg)  # ConfigError with a one-line message
    return table, spec.digest(table)


# ------------------------------------------------------------------------ locating


def preset_names() -> list[str]:
    """The presets shipped in ``ei_sim/presets`` (file stems)."""
    d = resources.files(PRESET_PACKAGE).joinpath(PRESET_DIR)
    try:
        return sorted(p.name.rsplit(".", 1)[0] for p in d.iterdir()
                      if p.name.endswith((".toml", ".yaml", ".yml")))
    except (FileNotFoundError, NotADirectoryError):
        return []


def locate(spec: str) -> tuple[str, str, str, Path | None]:
    """Resolve SPEC (a file, or a shipped preset's name) to (text, format, source, dir).

    A path that exists wins over a preset of the same name, so a user's local
    ``quick.toml`` is never shadowed.  ``dir`` anchors a relative ``config_file``.
    """
    p = Path(spec)
    if p.is_file():
        try:
            text = read_bounded_text(p, "sweep spec")
        except ConfigError as e:
            raise SpecError(str(e)) from None
        return text, _format_of(p.name), str(p), p.resolve().parent
    if p.exists():
        raise SpecError(f"sweep spec {spec!r} is not a file")
    d = resources.files(PRESET_PACKAGE).joinpath(PRESET_DIR)
    for ext in ("toml", "yaml", "yml"):
        f = d.joinpath(f"{spec}.{ext}")
        if "/" not in spec and f.is_file():
            return f.read_text(), _format_of(f.name), f"preset:{spec}", None
    names = ", ".join(preset_names()) or "none"
    raise SpecError(f"no sweep spec file or preset named {spec!r} (presets: {names})")


def _format_of(name: str) -> str:
    return "yaml" if name.endswith((".yaml", ".yml")) else "toml"


# ------------------------------------------------------------------------ parsing


def load_spec(spec: str) -> SweepSpec:
    """Locate, parse and validate a spec (see :func:`locate` and :func:`parse_spec`)."""
    text, fmt, source, base_dir = locate(spec)
    return parse_spec(text, fmt=fmt, source=source, base_dir=base_dir)


def parse_spec(text: str, *, fmt: str = "toml", source: str = "<spec>",
               base_dir: Path | None = None) -> SweepSpec:
    """Parse spec text and check everything that can be checked without running."""
    where = source
    try:
        if fmt == "yaml":
            data = parse_yaml(text)
            data = {} if data is None else data
        else:
            data = tomllib.loads(text)
    except (Exception, RecursionError) as e:  # each parser has its own error type; all mean "malformed"
        first = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise SpecError(f"{where}: malformed {fmt.upper()}: {first}") from None
    if not isinstance(data, dict):
        raise SpecError(f"{where}: expected a table of keys at the top level")
    unknown = [k for k in data if k not in TOP_KEYS]
    if unknown:
        raise SpecError(f"{where}: unknown key {unknown[0]!r} (allowed: {', '.join(TOP_KEYS)})")

    name = _string(data, "name", where, default=_default_name(source))
    description = _string(data, "description", where, default="")
    seeds = _seeds(data, where)

    try:
        base = world_config(_string(data, "world", where, default="teambots"))
    except ConfigError as e:
        raise SpecError(f"{where}: {e}") from None
    if "config_file" in data:
        cf = _string(data, "config_file", where)
        path = Path(cf) if Path(cf).is_absolute() or base_dir is None else base_dir / cf
        base = load_file(path, base)  # raises ConfigError naming the file
    if "config" in data:
        overrides = data["config"]
        if not isinstance(overrides, dict):
            raise SpecError(f"{where}: 'config' must be a table of config sections")
        _check_reserved(overrides, where)
        base = from_mapping(overrides, base, where=f"{where} [config]")
    duration = _number(data, "duration_s", where, default=base.duration_s)
    if not (duration > 0 and math.isfinite(duration)):
        raise SpecError(f"{where}: duration_s must be a positive number of seconds, got {duration}")
    checkpoints = _checkpoints(data, where, duration, base.checkpoints_s)
    base = replace(base, duration_s=duration, checkpoints_s=checkpoints)

    points = _points(data, where)
    combos = _vary(data, base, where)
    density = None
    if "density" in data:
        try:
            density = parse_density(str(data["density"]))
        except ConfigError as e:
            raise SpecError(f"{where}: {e}") from None
        sized = [k for k in DENSITY_FIELDS
                 if k.split(".")[1] in (data.get("config", {}).get("world", {}) or {})
                 or k in (data.get("vary") or {})
                 or any(k in b for b in (data.get("variants") or []) if isinstance(b, dict))]
        if sized:
            raise SpecError(f"{where}: density sizes the world itself; it cannot be combined "
                            f"with setting {sized[0]}")
    for values, vbase in combos or [({}, base)]:  # every point's config must be valid
        for p in points:
            try:
                cfg = replace(vbase, robots=p.robots, selector=p.selector,
                              cost=replace(vbase.cost, scenario=p.cost))
                (cfg if density is None else at_density(cfg, density)).validate()
            except ConfigError as e:
                at = f" ({_values_label(values)})" if values else ""
                raise SpecError(f"{where}: point {p.label}{at}: {e}") from None
    table, digest = None, ""
    if any(uses_thresholds(p.selector) for p in points):
        try:
            table, digest = load_acim_thresholds(base, next(p.selector for p in points
                                                            if uses_thresholds(p.selector)))
        except ConfigError as e:
            raise SpecError(f"{where}: {e}") from None
    total = len(points) * len(seeds) * max(1, len(combos))
    if total > MAX_TRIALS:
        raise SpecError(f"{where}: {total} trials; a sweep may hold at most {MAX_TRIALS}")
    variants = tuple(Variant(values, vbase, config_hash(vbase, density=density),
                             config_hash(vbase, digest, density)) for values, vbase in combos)
    return SweepSpec(name=name, description=description, points=tuple(points), seeds=seeds,
                     base=base, source=source, text=text, fmt=fmt,
                     config_hash=config_hash(base, density=density),
                     acim_hash=config_hash(base, digest, density),
                     thresholds=table, thresholds_digest=digest, variants=variants,
                     density=density)


#: at most this many ``[vary]`` combinations (a product grows fast)
MAX_VARIANTS = 256
#: at most this many trials in one sweep (points x seeds x combinations)
MAX_TRIALS = 1_000_000


def _vary(data: dict, base: TrialConfig, where: str) -> list[tuple[dict[str, Any], TrialConfig]]:
    """The sweep's variants of its base config: the ``[vary]`` table (dotted config field
    -> list of values; every combination, in the order written, the last field varying
    fastest), or ``[[variants]]`` blocks (each a table of dotted config fields -> one value:
    a designed experiment's points, e.g. docs/where_ei_works.md), each on top of ``base``."""
    if "vary" in data and "variants" in data:
        raise SpecError(f"{where}: [vary] and [[variants]] cannot both be given")
    if "vary" in data:
        combos = _vary_product(data["vary"], where)
    elif "variants" in data:
        combos = _variant_blocks(data["variants"], where)
    else:
        return []
    if len(combos) > MAX_VARIANTS:
        raise SpecError(f"{where}: {len(combos)} variants; at most {MAX_VARIANTS}")
    out: list[tuple[dict[str, Any], TrialConfig]] = []
    for values in combos:
        mapping: dict[str, dict[str, Any]] = {}
        for k, v in values.items():
            section, _, name = k.partition(".")
            mapping.setdefault(section, {})[name] = v
        try:
            vbase = from_mapping(mapping, base, where=f"{where} [vary]")
        except ConfigError as e:
            raise SpecError(str(e)) from None
        if any(vbase == b for _, b in out):
            raise SpecError(f"{where}: the sweep lists the same variant twice")
        out.append((values, vbase))
    return out


def _vary_key(key: Any, where: str) -> str:
    section, dot, _ = str(key).partition(".")
    if not dot or section not in ("world", "robot", "cost", "learning", "acim"):
        raise SpecError(f"{where}: [vary] key {key!r} must be SECTION.FIELD of a config section")
    if key == "cost.scenario":
        raise SpecError(f"{where}: [vary] must not set cost.scenario: list scenarios in 'costs'")
    return str(key)


def _vary_product(vary: Any, where: str) -> list[dict[str, Any]]:
    import itertools

    if not isinstance(vary, dict) or not vary:
        raise SpecError(f"{where}: [vary] must be a table of dotted config fields, each a list of values")
    axes: list[tuple[str, list]] = []
    for key, values in vary.items():
        _vary_key(key, where)
        if not isinstance(values, list) or not values:
            raise SpecError(f"{where}: [vary] {key} must be a non-empty list of values")
        axes.append((str(key), values))
    n = 1
    for _, values in axes:
        n *= len(values)
    if n > MAX_VARIANTS:
        raise SpecError(f"{where}: [vary] makes {n} combinations; at most {MAX_VARIANTS}")
    return [dict(zip((k for k, _ in axes), combo)) for combo in itertools.product(*(v for _, v in axes))]


def _variant_blocks(blocks: Any, where: str) -> list[dict[str, Any]]:
    if not isinstance(blocks, list) or not blocks or not all(isinstance(b, dict) for b in blocks):
        raise SpecError(f"{where}: 'variants' must be a non-empty list of tables ([[variants]] blocks)")
    if len(blocks) > MAX_VARIANTS:
        raise SpecError(f"{where}: {len(blocks)} variants; at most {MAX_VARIANTS}")
    return [{_vary_key(k, f"{where} [[variants]] block {i}"): v for k, v in b.items()}
            for i, b in enumerate(blocks, 1)]


def _default_name(source: str) -> str:
    if source.startswith("preset:"):
        return source.split(":", 1)[1]
    return Path(source).name.rsplit(".", 1)[0] or "sweep"


def _string(data: dict, key: str, where: str, default: str | None = None) -> str:
    if key not in data:
        if default is None:
            raise SpecError(f"{where}: missing {key!r}")
        return default
    v = data[key]
    if not isinstance(v, str) or (key in ("name", "config_file") and not v.strip()):
        raise SpecError(f"{where}: {key} must be a non-empty string, got {v!r}")
    if key == "name" and any(c in v for c in "/\\"):
        raise SpecError(f"{where}: name must not contain a path separator, got {v!r}")
    return v


def _number(data: dict, key: str, where: str, default: float) -> float:
    v = data.get(key, default)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise SpecError(f"{where}: {key} must be a number, got {v!r}")
    return float(v)


def _int(v: Any, what: str, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise SpecError(f"{where}: {what} must be an integer, got {v!r}")
    return v


def _list(data: dict, key: str, where: str) -> list:
    if key not in data:
        raise SpecError(f"{where}: missing {key!r} (a list)")
    v = data[key]
    if not isinstance(v, list):
        raise SpecError(f"{where}: {key} must be a list, got {v!r}")
    if not v:
        raise SpecError(f"{where}: {key} is empty; a sweep needs at least one value")
    seen = set()
    for x in v:
        if isinstance(x, (list, dict)):
            raise SpecError(f"{where}: {key} must be a flat list, got {x!r}")
        if x in seen:
            raise SpecError(f"{where}: {key} lists {x!r} twice")
        seen.add(x)
    return v


def _seeds(data: dict, where: str) -> tuple[int, ...]:
    has_trials, has_seeds = "trials" in data, "seeds" in data
    if has_trials and has_seeds:
        raise SpecError(f"{where}: give either 'trials' (with optional 'seed_base') or 'seeds', not both")
    if has_seeds:
        if "seed_base" in data:
            raise SpecError(f"{where}: 'seed_base' goes with 'trials', not with an explicit 'seeds' list")
        seeds = [_int(s, "every seed", where) for s in _list(data, "seeds", where)]
        if any(not 0 <= s < 2 ** 63 for s in seeds):
            raise SpecError(f"{where}: seeds must be integers in [0, 2**63)")
        return tuple(seeds)
    if not has_trials:
        raise SpecError(f"{where}: missing 'trials' (the number of seeds per point) or 'seeds'")
    k = _int(data["trials"], "trials", where)
    if not 1 <= k <= MAX_TRIALS:
        raise SpecError(f"{where}: trials must be in [1, {MAX_TRIALS}], got {excerpt(k)}")
    base = _int(data.get("seed_base", 0), "seed_base", where)
    if not 0 <= base < 2 ** 63 - k:
        raise SpecError(f"{where}: seed_base must be in [0, 2**63 - trials), got {excerpt(base)}")
    return tuple(range(base, base + k))


def _checkpoints(data: dict, where: str, duration: float,
                 inherited: tuple[float, ...]) -> tuple[float, ...]:
    """The spec's checkpoints; by default the config's that fall inside the trial
    (or just the trial's end), so that a short sweep never reports a checkpoint it
    did not reach."""
    if "checkpoints_s" not in data:
        inside = tuple(c for c in inherited if 0 < c <= duration)
        return inside or (duration,)
    cps = []
    for c in _list(data, "checkpoints_s", where):
        if isinstance(c, bool) or not isinstance(c, (int, float)) or not math.isfinite(c):
            raise SpecError(f"{where}: checkpoints_s must be numbers of seconds, got {c!r}")
        if not 0 < c <= duration:
            raise SpecError(f"{where}: checkpoint {c:g} s is outside the trial (0, {duration:g}] s")
        cps.append(float(c))
    if cps != sorted(cps):
        raise SpecError(f"{where}: checkpoints_s must be in increasing order")
    return tuple(cps)


def _check_reserved(overrides: dict, where: str) -> None:
    """The grid axes belong to the sweep; setting them in [config] would be ignored."""
    for k, hint in _RESERVED.items():
        if k in overrides or k in (overrides.get("trial") or {}):
            raise SpecError(f"{where}: [config] must not set {k!r}: {hint}")
    cost = overrides.get("cost")
    if isinstance(cost, dict) and "scenario" in cost:
        raise SpecError(f"{where}: [config] must not set cost.scenario: list scenarios in 'costs'")


def _points(data: dict, where: str) -> list[Point]:
    blocks: list[tuple[dict, str]]
    if "grid" in data:
        grid = data["grid"]
        if not isinstance(grid, list) or not grid or not all(isinstance(b, dict) for b in grid):
            raise SpecError(f"{where}: 'grid' must be a non-empty list of tables ([[grid]] blocks)")
        blocks = []
        for i, b in enumerate(grid, 1):
            bad = [k for k in b if k not in GRID_KEYS]
            if bad:
                raise SpecError(f"{where}: [[grid]] block {i}: unknown key {bad[0]!r} "
                                f"(allowed: {', '.join(GRID_KEYS)})")
            merged = {k: data[k] for k in GRID_KEYS if k in data}
            merged.update(b)
            blocks.append((merged, f"{where} [[grid]] block {i}"))
    else:
        blocks = [(data, where)]
    points: list[Point] = []
    seen: dict[Point, str] = {}
    for block, bwhere in blocks:
        robots = [_int(r, "every group size in robots", bwhere) for r in _list(block, "robots", bwhere)]
        for r in robots:
            if r < 1:
                raise SpecError(f"{bwhere}: group sizes must be >= 1, got {r}")
        selectors = _list(block, "selectors", bwhere)
        for s in selectors:
            if selector_registry.get(s) is None:
                raise SpecError(f"{bwhere}: {unknown_selector(s)}")
        costs = _list(block, "costs", bwhere)
        for c in costs:
            if c not in COST_SCENARIOS:
                raise SpecError(f"{bwhere}: unknown cost scenario {c!r}; expected one of "
                                f"{', '.join(COST_SCENARIOS)}")
        for c in costs:
            for s in selectors:
                for r in robots:
                    p = Point(c, s, r)
                    if p in seen:
                        raise SpecError(f"{bwhere}: point {p.label} is already in {seen[p]}")
                    seen[p] = bwhere
                    points.append(p)
    return points
