"""A recorded run, read back from its bag: the trial summary and the time series.

Pure: no rclpy, no message packages, no plotting.  ``ei-forage report`` and the tests
use it; :mod:`ei_sim.bags.plots` draws what it returns.

Why the summary is *recomputed* rather than copied: the bag is the evidence of what
happened in the run.  Recomputing the fields of ``ei-forage sim --json`` from the
per-tick messages and comparing them with the ``/trial/summary`` message the
simulator published checks the whole chain (simulator, robots, recorder, codecs), and
it still gives a summary when that message is missing (a recorder killed before the
end).  What comes from where:

=================  ==============================================================
field              recomputed from
=================  ==============================================================
pucks_delivered,   ``/world/pucks``: each puck's state (``position.z``); a puck that
delivered_at       is delivered (2) in the poses of tick k was delivered by the step
                   of tick k-1 (the simulator publishes the state each tick's
                   observations see, i.e. after the previous step)
conflicts,         ``/robot_<i>/telemetry``: the closed conflict events (deduplicated
method_uses,       by robot and event index: transient-local telemetry may arrive
events_digest      twice)
fuel_spent,        ``/robot_<i>/observation``: each robot's fuel gauge, first reading
dead_robots        minus last; a robot whose last reading is 0 under a fuel-limited
                   cost scenario is out of fuel
seed, selector,    the run's config (``/trial/summary`` carries it as ``config``; a
cost, duration_s   bag without it falls back to what the bag shows: robots from the
robots             topics, dt from ``/clock``, selector from the telemetry labels)
=================  ==============================================================

Why it is fast: the file is iterated once, raw, and almost nothing is decoded per
message.  Commands and markers are skipped; of each observation only the tick and
the fuel gauge are sliced out (fixed byte offsets, since the layout label is fixed);
clock and pose messages are kept raw and decoded afterwards in one numpy view per
topic (all messages of a topic have the same size).  Only telemetry (a few per robot
per minute) and the summary are decoded in full.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ei_coordination.config import ConfigError, TrialConfig, from_mapping, world_config
from ei_msgs_py import codecs, topics
from ei_msgs_py.bag import CUSTOM_DATA_RECORD, BagReader, open_bag
from ei_msgs_py.bag.errors import BagError, MissingTopicsError, TruncatedBagError
from ei_msgs_py.records import ConflictEvent, Method

from ei_sim.world.summary import (FIELDS, RECOMPUTED_FIELDS, TrialSummary, events_digest,
                               method_uses, regime, reported_checkpoints)

__all__ = ["BagRun", "SUMMARY_FIELDS", "RECOMPUTED_FIELDS", "describe_diagnostics", "read_run", "recompute_summary",
           "compare_summaries", "method_timeline", "method_share", "q_timeline"]

SUMMARY_FIELDS = FIELDS  # the recorded summary message's fields (world.summary's schema)

_ROBOT_TOPIC = re.compile(r"^/robot_(\d+)/(observation|command|telemetry)$")
_OBS, _TEL, _CLOCK, _ROBOTS, _PUCKS, _SUMMARY, _DIAGNOSTICS = range(7)
_REQUIRED = (topics.CLOCK, topics.ROBOT_POSES, topics.PUCK_POSES)


@dataclass
class PoseSeries:
    """One pose topic over the run: stamps (ns) and an (T, n, 7) array x y z qx qy qz qw."""

    stamps_ns: np.ndarray
    poses: np.ndarray

    @property
    def yaw(self) -> np.ndarray:
        qz, qw = self.poses[..., 5], self.poses[..., 6]
        return 2.0 * np.arctan2(qz, qw)


@dataclass
class BagRun:
    """Everything the report needs from one bag, read in one pass."""

    path: Path
    config: TrialConfig
    config_known: bool  # False: config fields are defaults or inferred from the bag
    seed: int | None
    cost: str | None
    recorded_summary: dict | None  # the /trial/summary message's fields, if recorded
    n_robots: int
    period_ns: int
    clock_ns: np.ndarray  # recorded /clock stamps
    robots: PoseSeries
    pucks: PoseSeries
    delivery_ticks: list[int]
    events: list[ConflictEvent]  # deduplicated, in (start tick, robot) order
    fuel_ticks: list[np.ndarray]  # per robot: observation ticks
    fuel: list[np.ndarray]  # per robot: fuel gauge at those ticks
    message_count: int
    truncation: TruncatedBagError | None
    notes: list[str] = field(default_factory=list)
    #: the /trial/diagnostics message (what the graph dropped, lost, declared dead), if any
    diagnostics: dict | None = None

    @property
    def dt(self) -> float:
        return self.period_ns / 1e9

    @property
    def last_tick(self) -> int:
        """The last tick whose world state the bag holds (-1 without poses)."""
        if self.pucks.stamps_ns.size == 0:
            return -1
        return codecs.stamp_to_tick(int(self.pucks.stamps_ns[-1]), self.period_ns)

    @property
    def complete(self) -> bool:
        """The bag covers the whole trial (its final world state is recorded)."""
        return self.config_known and self.last_tick >= self.config.ticks

    def tick_of(self, stamps_ns: np.ndarray) -> np.ndarray:
        return np.rint(np.asarray(stamps_ns, dtype=np.float64) / self.period_ns).astype(np.int64)


# ------------------------------------------------------------------ reading


def _classify(names: list[str]) -> tuple[dict[str, tuple[int, int]], int]:
    """topic -> (kind, robot index) for the topics the report reads; robot count."""
    kinds: dict[str, tuple[int, int]] = {topics.CLOCK: (_CLOCK, -1),
                                        topics.ROBOT_POSES: (_ROBOTS, -1),
                                        topics.PUCK_POSES: (_PUCKS, -1),
                                        topics.SUMMARY: (_SUMMARY, -1),
                                        topics.DIAGNOSTICS: (_DIAGNOSTICS, -1),
                                        topics.DEAD_TELEMETRY: (_TEL, -1)}
    robots = -1
    out: dict[str, tuple[int, int]] = {}
    for name in names:
        if name in kinds:
            out[name] = kinds[name]
            continue
        m = _ROBOT_TOPIC.match(name)
        if m is None:
            continue
        i = int(m.group(1))
        robots = max(robots, i)
        if m.group(2) == "observation":
            out[name] = (_OBS, i)
        elif m.group(2) == "telemetry":
            out[name] = (_TEL, i)
    return out, robots + 1


def _check_topics(reader: BagReader, names: list[str], n_robots: int) -> None:
    """A clear error for a bag that is not the recording of a foraging run."""
    missing = [t for t in _REQUIRED if t not in names]
    if n_robots == 0:
        missing += [topics.observation(0), topics.telemetry(0)]
    else:
        for i in range(n_robots):
            missing += [t for t in (topics.observation(i), topics.telemetry(i)) if t not in names]
    if missing:
        raise MissingTopicsError(reader.path, missing, names)


def _summary_record(data: bytes) -> dict | None:
    try:
        value = json.loads(codecs.decode_string(data))
    except (codecs.CodecError, ValueError, UnicodeDecodeError, RecursionError):
        return None
    return value if isinstance(value, dict) else None


def describe_diagnostics(diagnostics: dict | None) -> str | None:
    """One line for what a run's graph dropped, lost or declared dead (None when nothing
    was, or the bag has no /trial/diagnostics); a value of the wrong shape is said so."""
    if diagnostics is None:
        return None
    dropped = diagnostics.get("dropped", {})
    ok = (isinstance(dropped, dict) and all(isinstance(k, str) and type(v) is int and v >= 0
                                            for k, v in dropped.items()))
    if not ok:
        return "the /trial/diagnostics message is not the simulator's layout; ignored"
    parts = [f"{k} {v}" for k, v in sorted(dropped.items())[:20]]
    more = len(dropped) - len(parts)
    out = []
    if parts:
        out.append(f"messages dropped by the simulator: {', '.join(parts)}"
                   + (f" and {more} more topics" if more > 0 else ""))
    robots = diagnostics.get("robots_dropped", {})  # the robots' own counts (final telemetry)
    if isinstance(robots, dict) and robots and all(
            isinstance(k, str) and type(v) is int and v >= 0 for k, v in robots.items()):
        shown = [f"{k} {v}" for k, v in sorted(robots.items())[:20]]
        out.append(f"messages dropped by the robots: {', '.join(shown)}"
                   + (f" and {len(robots) - len(shown)} more topics"
                      if len(robots) > len(shown) else ""))
    for key, what in (("dead", "robots declared dead"), ("missing_final", "no final telemetry from")):
        v = diagnostics.get(key)
        if isinstance(v, list) and v and all(type(x) is int for x in v):
            out.append(f"{what}: {v[:20]}")
    return "; ".join(out) or None


def _config_from(record: dict | None, reader: BagReader
                 ) -> tuple[dict | None, int | None, str]:
    """The run's config mapping and seed, and where they were found.

    The project's recorder puts them in the bag's ``custom_data`` (``ei.config``,
    ``ei.seed``): in the rosbag2 metadata written when the bag is closed, and in a
    metadata record at the start of the file, which a bag cut short still has.  A
    summary message that carries a ``config`` object is accepted too.
    """
    if record is not None and isinstance(record.get("config"), dict):
        return record["config"], _int_or_none(record.get("seed")), "/trial/summary"
    try:
        meta = reader.rosbag2_metadata() or {}
    except Exception:  # noqa: BLE001 - bad metadata YAML must not stop a report
        meta = {}
    custom = meta.get("custom_data") if isinstance(meta, dict) else None
    found = _parse_custom_data(custom)
    if found is not None:
        return (*found, "the bag's rosbag2 custom_data")
    try:
        early = reader.metadata().get(CUSTOM_DATA_RECORD)
    except Exception:  # noqa: BLE001 - a damaged record must not stop a report
        early = None
    found = _parse_custom_data(early)
    if found is not None:
        return (*found, f"the bag's {CUSTOM_DATA_RECORD!r} metadata record")
    return None, None, ""


def _parse_custom_data(custom: object) -> tuple[dict, int | None] | None:
    """(config, seed) from a custom_data map with ``ei.config`` (JSON) and ``ei.seed``."""
    if not isinstance(custom, dict) or not custom.get("ei.config"):
        return None
    try:
        value = json.loads(str(custom["ei.config"]))
    except ValueError:
        return None
    if not isinstance(value, dict):
        return None
    seed = custom.get("ei.seed")
    try:
        seed = int(str(seed)) if seed is not None else None
    except ValueError:
        seed = None
    return value, seed


def _stack_poses(raw: list[bytes], what: str, notes: list[str]) -> PoseSeries:
    """Decode a pose topic in one numpy view when all its messages have one size."""
    if not raw:
        return PoseSeries(np.zeros(0, dtype=np.int64), np.zeros((0, 0, 7)))
    first_stamp, _, first = codecs.decode_pose_array(raw[0])
    size = len(raw[0])
    if all(len(r) == size for r in raw):
        head = size - first.size * 8
        block = np.frombuffer(b"".join(raw), dtype=np.uint8).reshape(len(raw), size)
        sec = block[:, 4:8].copy().view("<i4")[:, 0].astype(np.int64)
        nsec = block[:, 8:12].copy().view("<u4")[:, 0].astype(np.int64)
        poses = block[:, head:].copy().view("<f8").reshape(len(raw), first.shape[0], 7)
        return PoseSeries(sec * 1_000_000_000 + nsec, poses)
    notes.append(f"{what}: messages of different sizes; decoded one by one")
    stamps, arrays = [], []
    n = first.shape[0]
    for r in raw:
        s, _, a = codecs.decode_pose_array(r)
        if a.shape[0] != n:
            raise BagError(f"{what}: pose arrays change size ({n} -> {a.shape[0]})")
        stamps.append(s)
        arrays.append(a)
    return PoseSeries(np.array(stamps, dtype=np.int64), np.stack(arrays))


def _obs_offsets(sample: bytes) -> int:
    """Byte offset of value 0 in an observation message (fixed: the label is fixed)."""
    dims, _, values = codecs.decode_float64_array(sample)
    if not dims or dims[0][0] != codecs.OBSERVATION_LABEL:
        raise codecs.CodecError(f"not an {codecs.OBSERVATION_LABEL} message")
    return len(sample) - 8 * values.size


@dataclass
class _RawRun:
    """What the one pass over a bag keeps: raw bytes, sliced or whole, for decoding after."""

    clock: list[bytes]
    robots: list[bytes]
    pucks: list[bytes]
    telemetry: list[bytes]
    summary: bytes | None
    diagnostics: bytes | None
    obs_tick: list[bytearray]  # per robot: the observations' tick values, float64 bytes
    obs_fuel: list[bytearray]  # per robot: their fuel gauges, float64 bytes
    count: int  # messages in the bag


def read_run(path: str | os.PathLike[str], *, strict: bool = False) -> BagRun:
    """Read a run's bag once.  Raises :class:`BagError` subclasses for unusable input
    (:class:`MissingTopicsError` for a bag that is not a foraging run; with ``strict``,
    :class:`TruncatedBagError` for a cut one).  A truncation is not logged here: it is in
    :attr:`BagRun.truncation`, for the caller to report once."""
    quiet_bag_log()
    reader = open_bag(path, strict=strict)
    names = list(reader.topics())
    kinds, n_robots = _classify(names)
    _check_topics(reader, names, n_robots)
    if strict:
        reader.raise_if_truncated()
    raw = _one_pass(reader, kinds, n_robots)
    truncation = reader.truncation()
    # the truncation is reported by the caller, with the counts; drop the reader's note
    notes = [n for n in reader.notes if "ends before its footer" not in n]

    diagnostics = _summary_record(raw.diagnostics) if raw.diagnostics is not None else None
    if raw.diagnostics is not None and diagnostics is None:
        notes.append("/trial/diagnostics is not a JSON object; ignored")
    record = _summary_record(raw.summary) if raw.summary is not None else None
    if raw.summary is not None and record is None:
        notes.append("/trial/summary is not a JSON object; ignored")
    cfg, config_known, recorded, seed = _run_config(record, reader, n_robots, notes)

    # -- clock, poses
    clock = np.array([codecs.decode_clock(c) for c in raw.clock], dtype=np.int64) \
        if len(raw.clock) < 2 else _clock_bulk(raw.clock)
    period_ns = codecs.dt_ns(cfg.world.dt)
    if not config_known:
        period_ns = _infer_period(clock, period_ns, notes)
        cfg = replace(cfg, world=replace(cfg.world, dt=period_ns / 1e9))
    if config_known and cfg.robots != n_robots:
        notes.append(f"config says {cfg.robots} robots, the bag has topics of {n_robots}")
    robots = _stack_poses(raw.robots, topics.ROBOT_POSES, notes)
    pucks = _stack_poses(raw.pucks, topics.PUCK_POSES, notes)
    delivery_ticks = _delivery_ticks(pucks, period_ns, notes)

    # -- telemetry
    events, selector_seen = _events(raw.telemetry, notes)
    if not config_known and selector_seen:
        cfg = replace(cfg, selector=selector_seen)

    # -- fuel gauges
    fuel_ticks = [np.frombuffer(bytes(b), dtype="<f8").astype(np.int64) for b in raw.obs_tick]
    fuel = [np.frombuffer(bytes(b), dtype="<f8").copy() for b in raw.obs_fuel]
    cost = cfg.cost.scenario if config_known else None
    if not config_known:
        notes.append("the bag holds no trial config (it is in the rosbag2 metadata a "
                     "recorder writes at close): seed, cost and duration unknown; dt from /clock, "
                     "selector from telemetry, checkpoints and arena geometry are defaults")
    return BagRun(path=reader.path, config=cfg, config_known=config_known, seed=seed,
                  cost=cost, recorded_summary=recorded, n_robots=n_robots,
                  period_ns=period_ns, clock_ns=clock, robots=robots, pucks=pucks,
                  delivery_ticks=delivery_ticks, events=events, fuel_ticks=fuel_ticks,
                  fuel=fuel, message_count=raw.count, truncation=truncation, notes=notes,
                  diagnostics=diagnostics)


def _one_pass(reader: BagReader, kinds: dict[str, tuple[int, int]], n_robots: int) -> _RawRun:
    """The one pass over the file: raw bytes only, sliced or kept for a bulk decode."""
    clock_raw: list[bytes] = []
    robots_raw: list[bytes] = []
    pucks_raw: list[bytes] = []
    telemetry_raw: list[bytes] = []
    summary_raw: bytes | None = None
    diagnostics_raw: bytes | None = None
    obs_tick = [bytearray() for _ in range(n_robots)]
    obs_fuel = [bytearray() for _ in range(n_robots)]
    obs_off = -1
    count = 0
    obs_code = _OBS
    for topic, _type, _t, data in reader.iter_messages():
        count += 1
        kind = kinds.get(topic)
        if kind is None:
            continue
        code, i = kind
        if code == obs_code:
            if obs_off < 0:
                obs_off = _obs_offsets(data)
            obs_tick[i] += data[obs_off + 8 * codecs.OBS_TICK:obs_off + 8 * codecs.OBS_TICK + 8]
            obs_fuel[i] += data[obs_off + 8 * codecs.OBS_FUEL:obs_off + 8 * codecs.OBS_FUEL + 8]
        elif code == _CLOCK:
            clock_raw.append(data)
        elif code == _ROBOTS:
            robots_raw.append(data)
        elif code == _PUCKS:
            pucks_raw.append(data)
        elif code == _TEL:
            telemetry_raw.append(data)
        elif code == _DIAGNOSTICS:
            diagnostics_raw = data
        else:
            summary_raw = data
    return _RawRun(clock_raw, robots_raw, pucks_raw, telemetry_raw, summary_raw,
                   diagnostics_raw, obs_tick, obs_fuel, count)


def _run_config(record: dict | None, reader: BagReader, n_robots: int, notes: list[str]
                ) -> tuple[TrialConfig, bool, dict | None, int | None]:
    """The run's config, whether it is known (rather than defaults), the recorded
    summary's fields and the seed."""
    mapping, meta_seed, source = _config_from(record, reader)
    cfg = TrialConfig(robots=max(n_robots, 1))
    config_known = False
    if mapping is not None:
        try:
            # a bag recorded before world models existed has no world.model: the solver world
            made_before = isinstance(mapping, dict) and not (isinstance(mapping.get("world"), dict)
                                                            and "model" in mapping["world"])
            cfg = from_mapping(mapping, world_config("solver") if made_before else TrialConfig(),
                               where=source)
            config_known = True
        except ConfigError as e:
            notes.append(f"config in {source} unusable ({e}); using defaults")
    recorded = None
    if record is not None:
        inner = record.get("summary") if isinstance(record.get("summary"), dict) else record
        recorded = {k: inner[k] for k in SUMMARY_FIELDS if k in inner}
    seed = meta_seed
    if seed is None and recorded:
        seed = _int_or_none(recorded.get("seed"))
    return cfg, config_known, recorded, seed


def _delivery_ticks(pucks: PoseSeries, period_ns: int, notes: list[str]) -> list[int]:
    """The deliveries' ticks: a delivered count rising between consecutive puck-pose
    ticks (a puck delivered in the poses of tick k was delivered by the step of k-1)."""
    out: list[int] = []
    if pucks.stamps_ns.size:
        delivered = (pucks.poses[:, :, 2] == 2.0).sum(axis=1)
        ticks = np.rint(pucks.stamps_ns / period_ns).astype(np.int64)
        gaps = int(np.count_nonzero(np.diff(ticks) != 1))
        if gaps:
            notes.append(f"{topics.PUCK_POSES}: {gaps} gaps in the tick sequence; a delivery "
                         "in a gap is dated at the next recorded tick")
        rises = np.diff(delivered, prepend=0)
        for k in np.flatnonzero(rises > 0):
            out += [int(ticks[k]) - 1] * int(rises[k])
    return out


def quiet_bag_log() -> None:
    """Silence the bag reader's own truncation warning (logged through :mod:`logging`,
    which without a handler prints a bare line on stderr): the commands report the
    truncation themselves, on one line with the counts."""
    import logging

    logging.getLogger("ei_msgs_py.bag").setLevel(logging.ERROR)


def _int_or_none(v: Any) -> int | None:
    return int(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None


def _clock_bulk(raw: list[bytes]) -> np.ndarray:
    if all(len(r) == 12 for r in raw):
        block = np.frombuffer(b"".join(raw), dtype=np.uint8).reshape(len(raw), 12)
        sec = block[:, 4:8].copy().view("<i4")[:, 0].astype(np.int64)
        nsec = block[:, 8:12].copy().view("<u4")[:, 0].astype(np.int64)
        return sec * 1_000_000_000 + nsec
    return np.array([codecs.decode_clock(c) for c in raw], dtype=np.int64)


def _infer_period(clock: np.ndarray, default: int, notes: list[str]) -> int:
    if clock.size < 2:
        notes.append(f"too few /clock messages to measure dt; assumed {default / 1e9:g} s")
        return default
    d = np.diff(clock)
    d = d[d > 0]
    if d.size == 0:
        return default
    return int(np.median(d))


def _events(raw: list[bytes], notes: list[str]) -> tuple[list[ConflictEvent], str]:
    """Decode telemetry, drop repeats (same robot and event index), order by start."""
    seen: dict[tuple[int, int], ConflictEvent] = {}
    totals: dict[int, int] = {}
    selector = ""
    bad = 0
    for data in raw:
        try:
            t = codecs.decode_telemetry(data)
        except codecs.CodecError:
            bad += 1
            continue
        selector = selector or t.selector
        totals[t.robot] = max(totals.get(t.robot, 0), t.total)
        for e in t.events:
            seen.setdefault((e.robot, e.index), e)
    if bad:
        notes.append(f"{bad} telemetry messages could not be decoded; skipped")
    for robot, total in sorted(totals.items()):
        have = sum(1 for (r, _) in seen if r == robot)
        if have < total:
            notes.append(f"robot {robot}: telemetry counts {total} events, the bag holds {have}")
    events = sorted(seen.values(), key=lambda e: (e.start_tick, e.robot, e.index))
    return events, selector


# ------------------------------------------------------------------ summary


def recompute_summary(run: BagRun) -> TrialSummary:
    """The summary ``ei-forage sim --json`` gives, from the recorded per-tick messages."""
    cfg = run.config
    # deliveries are known through the step before the last recorded world state
    covered = cfg.ticks if run.complete else run.last_tick - 1
    delivered_at: dict[str, int | None] = {}
    checkpoints = reported_checkpoints(cfg) if run.config_known else cfg.checkpoint_ticks()
    for label, tick in checkpoints.items():
        reached = tick <= covered and (not run.config_known or tick <= cfg.ticks)
        delivered_at[label] = (sum(1 for t in run.delivery_ticks if t <= tick)
                               if reached else None)
    fuel_spent = 0.0
    dead = 0
    limited = cfg.cost.limited if run.config_known else None
    for i, f in enumerate(run.fuel):
        if f.size == 0:
            continue
        start = f[0] if run.fuel_ticks[i][0] == 0 else cfg.cost.fuel_capacity
        fuel_spent += float(start - f[-1])
        if (limited or (limited is None and f[0] != f[-1])) and f[-1] <= 0.0:
            dead += 1
    return TrialSummary(
        seed=run.seed,
        robots=run.n_robots,
        selector=cfg.selector,
        cost=run.cost,
        duration_s=cfg.duration_s if run.config_known else None,
        pucks_delivered=len(run.delivery_ticks),
        delivered_at=delivered_at,
        conflicts=len(run.events),
        fuel_spent=round(fuel_spent, 6),
        method_uses=method_uses(run.events),
        dead_robots=dead,
        events_digest=events_digest(run.events),
        **regime(run.events, run.n_robots, cfg.ticks, cfg.world.dt),
    )


def compare_summaries(recomputed: TrialSummary, recorded: dict | None,
                      fuel_tolerance: float = 1e-6) -> list[str]:
    """Human-readable differences of the recomputed fields from the recorded ones.

    Fuel is compared within ``fuel_tolerance``: the simulator sums each robot's burns,
    the report differences its gauge readings, and the two round differently in the
    last bits.
    """
    if recorded is None:
        return []
    out = []
    for key in RECOMPUTED_FIELDS:
        if key not in recorded:
            continue
        a, b = getattr(recomputed, key), recorded[key]
        if key == "fuel_spent" and isinstance(a, (int, float)) and isinstance(b, (int, float)):
            if abs(a - b) > fuel_tolerance * max(1.0, abs(b)):
                out.append(f"{key}: bag {a} vs run {b}")
        elif a != b:
            out.append(f"{key}: bag {a} vs run {b}")
    return out


# ------------------------------------------------------------ time series


def method_timeline(run: BagRun) -> dict[int, list[tuple[float, float, Method]]]:
    """Per robot: (start s, end of active interval s, method) of each conflict event."""
    out: dict[int, list[tuple[float, float, Method]]] = {i: [] for i in range(run.n_robots)}
    dt = run.dt
    for e in run.events:
        out.setdefault(e.robot, []).append((e.start_tick * dt, e.active_end_tick * dt, e.method))
    return out


def method_share(run: BagRun, bins: int = 120, *, every_robot: bool = False
                 ) -> tuple[np.ndarray, dict[Method | None, np.ndarray]]:
    """The population's mix of methods over time: at each time, the share of robots
    whose latest choice is each method.  By default the robots that never chose yet are
    left out (NaN before anyone has chosen); with ``every_robot`` the shares are of all
    the robots, and key None holds those that have not chosen yet (the shares sum to 1).

    Returns (times in s, method -> share in [0, 1]).
    """
    end = max(run.last_tick, max((e.active_end_tick for e in run.events), default=0), 1)
    ticks = np.linspace(0, end, bins + 1)[1:]
    latest = np.full((run.n_robots, ticks.size), -1, dtype=np.int64)
    for i in range(run.n_robots):
        evs = [e for e in run.events if e.robot == i]
        if not evs:
            continue
        starts = np.array([e.start_tick for e in evs])
        methods = np.array([int(e.method) for e in evs])
        k = np.searchsorted(starts, ticks, side="right") - 1
        latest[i] = np.where(k >= 0, methods[np.maximum(k, 0)], -1)
    chosen = (latest >= 0).sum(axis=0)
    shares: dict[Method | None, np.ndarray] = {}
    if every_robot:
        n = max(run.n_robots, 1)
        for m in Method:
            shares[m] = (latest == int(m)).sum(axis=0) / n
        shares[None] = (latest < 0).sum(axis=0) / n
        return ticks * run.dt, shares
    with np.errstate(invalid="ignore", divide="ignore"):
        for m in Method:
            shares[m] = np.where(chosen > 0, (latest == int(m)).sum(axis=0) / chosen, np.nan)
    return ticks * run.dt, shares


def q_timeline(run: BagRun) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per Q-value name: (times in s, mean over every robot of the run) of the robots'
    Q-values, from 0 s: a robot counts with its initial value (``learning.q_init``) until
    its first update, and each value is held from the moment the robot learned it (when
    the event closes, at the end of its passive interval: the robot's next conflict) until
    its next update; empty for selectors without Q-values."""
    names = []
    for e in run.events:
        for k in e.q:
            if k not in names:
                names.append(k)
    if not names:
        return {}
    updates = sorted(((e.next_start_tick, e.robot, e.q) for e in run.events if e.q),
                     key=lambda u: (u[0], u[1]))
    q0 = float(run.config.learning.q_init)
    current: dict[str, dict[int, float]] = {k: {i: q0 for i in range(run.n_robots)} for k in names}
    out_t: list[float] = [0.0]
    out_v: dict[str, list[float]] = {k: [q0] if run.n_robots else [float("nan")] for k in names}
    for j, (tick, robot, q) in enumerate(updates):
        for k, v in q.items():
            current[k][robot] = v
        if j + 1 < len(updates) and updates[j + 1][0] == tick:
            continue  # one point per tick: after every update of that tick
        out_t.append(tick * run.dt)
        for k in names:
            vals = list(current[k].values())
            out_v[k].append(float(np.mean(vals)) if vals else float("nan"))
    t = np.array(out_t)
    return {k: (t, np.array(out_v[k])) for k in names}


def method_at(run: BagRun, tick: int) -> np.ndarray:
    """Each robot's method at ``tick`` (-1: not coordinating), from the event intervals.

    An event's active interval is [start, active end): at its end tick the robot is
    back at its task.  The events still active when the trial ended are the exception:
    the end of the trial closes them (``Controller.finish``) with the trial's last tick
    as their active end, so at that tick the robot is still in its method."""
    out = np.full(run.n_robots, -1, dtype=np.int64)
    end = run.config.ticks if run.config_known else run.last_tick
    for e in run.events:
        cut_by_end = e.active_end_tick == end == tick and e.start_tick < tick
        if (e.start_tick <= tick < e.active_end_tick or cut_by_end) and 0 <= e.robot < run.n_robots:
            out[e.robot] = int(e.method)
    return out


def fuel_at(run: BagRun, tick: int) -> np.ndarray:
    """Each robot's fuel gauge at ``tick`` (its last reading at or before it; NaN if none)."""
    out = np.full(run.n_robots, np.nan)
    for i in range(run.n_robots):
        k = np.searchsorted(run.fuel_ticks[i], tick, side="right") - 1
        if k >= 0:
            out[i] = run.fuel[i][k]
    return out
