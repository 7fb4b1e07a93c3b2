"""Empirical games from a trial's conflict telemetry, and the Assumption 1 check.

Section V models a conflict between two robots as a matrix game whose payoffs are -EI.
This module estimates that game from what a trial actually did:

1. :func:`load_events` reads the JSON-lines events file that ``ei-forage sim --events``
   writes (one closed :class:`~ei_msgs_py.records.ConflictEvent` a line);
2. :func:`pair_events` finds *paired conflicts*: robot A's event names B as ``other``,
   B's names A, and their start ticks differ by at most ``tol_ticks``.  Each event is
   used at most once;
3. :func:`build_empirical` gathers, for each ordered pair (own method, other's method),
   the samples of I^a, I^p, C and EI of the robot on that side, and builds the games.

Why the empirical game is *symmetric*: robots are anonymous and have no roles (the
paper's randomized anonymous matching), so "row" and "column" are just the two seats of
a conflict.  Every paired conflict with methods (a, b) therefore contributes its a-side
to cell (a, b) and its b-side to cell (b, a); the row payoff of cell (i, j) is the mean
-EI of a robot that used i against j, and the column payoff is the row payoff of (j, i).

Confidence intervals are Student-t intervals over *conflicts*: in a diagonal cell both
sides of one conflict are samples of the same cell and are not independent, so the two
are averaged into one observation before the interval is computed.  Successive events
of one robot are also correlated in time, which these intervals ignore; read them as
optimistic.

Assumption 1 (:func:`halves_drift`, :func:`group_size_drift`) says I^a, I^p and C of a
method do not depend on when (or, by extension, in how large a group) the conflict
happens.  Section V-D argues it holds only approximately; these functions measure how
far it fails on a run: early versus late half of the trial, and across group sizes when
several event files are given.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np
from ei_coordination.intervals import mean_interval
from ei_msgs_py.records import ConflictEvent, Method

from ei_coordination.config import ConfigError, check_regular_file
from ei_sim.experiments.game import matrix as gm

#: The per-side quantities estimated for each cell, in the order they are reported.
QUANTITIES: tuple[str, ...] = ("i_active", "i_passive", "c", "ei")
#: Confidence level of every interval in this module.
CONFIDENCE = 0.95


class EmpiricalError(ValueError):
    """Telemetry that cannot give an empirical game (bad input for the CLI)."""


# ------------------------------------------------------------------------ loading


@dataclass(frozen=True)
class TrialEvents:
    """The valid conflict events of one trial (one events file)."""

    source: str
    events: tuple[ConflictEvent, ...]
    group_size: int
    n_lines: int
    n_invalid: int  # events dropped: non-finite EI, or a cycle of zero/negative length

    @property
    def end_tick(self) -> int:
        """The trial's last tick we know of: the latest c_{j+1} (trial end for last events)."""
        return max((e.next_start_tick for e in self.events), default=0)


def _event_is_valid(e: ConflictEvent) -> bool:
    """EI is defined (finite, positive cycle) and the timeline is ordered."""
    return (e.start_tick <= e.active_end_tick <= e.next_start_tick
            and e.next_start_tick > e.start_tick
            and math.isfinite(e.ei) and math.isfinite(e.c))


def parse_events(lines: Iterable[str], source: str = "<events>", dt: float = 0.1,
                 group_size: int | None = None) -> TrialEvents:
    """Parse JSON lines of conflict events; blank lines are skipped.

    A malformed line (bad JSON, missing field, unknown method) is an
    :class:`EmpiricalError` naming the line, because a half-read file would silently
    bias every estimate.  Events whose EI is undefined are dropped and counted.
    """
    events: list[ConflictEvent] = []
    n_lines = 0
    n_invalid = 0
    for lineno, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line:
            continue
        n_lines += 1
        try:
            d = json.loads(line)
        except (ValueError, RecursionError):  # said again, as one line naming the line
            d = gm.parse_json(line, f"{source}:{lineno}", EmpiricalError, "not valid JSON")
        if not isinstance(d, dict):
            raise EmpiricalError(f"{source}:{lineno}: expected a JSON object per line")
        try:
            ev = ConflictEvent.from_json(d, dt)
        except KeyError as exc:
            raise EmpiricalError(f"{source}:{lineno}: missing field {exc.args[0]!r}") from None
        except (TypeError, ValueError, AttributeError) as exc:
            raise EmpiricalError(f"{source}:{lineno}: bad field value ({exc})") from None
        if _event_is_valid(ev):
            events.append(ev)
        else:
            n_invalid += 1
    robots = {e.robot for e in events} | {e.other for e in events if e.other >= 0}
    size = int(group_size) if group_size is not None else len(robots)
    return TrialEvents(source, tuple(events), size, n_lines, n_invalid)


def load_events(path: str | Path, dt: float = 0.1, group_size: int | None = None) -> TrialEvents:
    """Read one events file (JSON lines).  ``group_size`` defaults to the number of
    distinct robot ids seen in it (as ``robot`` or ``other``), a lower bound on the team
    size since a robot without any conflict leaves no trace."""
    p = Path(path)
    try:
        size = check_regular_file(p, "events file").st_size
    except ConfigError as exc:
        raise EmpiricalError(str(exc)) from None
    try:
        if size > MAX_EVENTS_BYTES:
            raise EmpiricalError(f"events file {p} is larger than {MAX_EVENTS_BYTES >> 20} MiB")
        with p.open(encoding="utf-8", errors="strict") as fh:
            return parse_events(_bounded_lines(fh, str(p)), str(p), dt, group_size)
    except OSError as exc:
        raise EmpiricalError(f"cannot read events file {p}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise EmpiricalError(f"events file {p} is not UTF-8 text (byte {exc.start})") from None


#: an events file of a 20-minute, 39-robot trial is under 2 MiB; a swarm's, tens.  The
#: bound is what ``game`` reads and analyses in under 10 s (scripts/bench_game.py,
#: docs/game.md "Limits"); 1 GiB took over 30 s and 1.6 GB of memory
MAX_EVENTS_BYTES = 32 << 20
MAX_EVENT_LINE = 1 << 16


def _bounded_lines(fh, source: str):
    """The file's lines, each at most ``MAX_EVENT_LINE`` characters and without NUL."""
    for lineno, line in enumerate(iter(lambda: fh.readline(MAX_EVENT_LINE + 1), ""), start=1):
        if len(line) > MAX_EVENT_LINE or "\0" in line:
            raise EmpiricalError(f"{source}:{lineno}: not an events line (binary or longer "
                                 f"than {MAX_EVENT_LINE} characters)")
        yield line


# ------------------------------------------------------------------------ pairing


@dataclass(frozen=True)
class PairedConflict:
    """Two events, one per robot, that are the same conflict seen from both sides."""

    a: ConflictEvent
    b: ConflictEvent
    trial: int = 0


def pair_events(events: Sequence[ConflictEvent], tol_ticks: int = 5,
                trial: int = 0) -> list[PairedConflict]:
    """Paired conflicts of one trial (robot ids are only meaningful within a trial).

    For each unordered robot pair {A, B}, A's events naming B and B's events naming A
    are merged in start-tick order by a two-pointer sweep that pairs the earliest
    compatible events (|start difference| <= tol_ticks); on a line with a fixed window
    this greedy sweep yields a maximum matching, and it uses each event at most once.
    """
    if tol_ticks < 0:
        raise EmpiricalError(f"pairing tolerance must be >= 0 ticks, got {tol_ticks}")
    by_dir: dict[tuple[int, int], list[ConflictEvent]] = defaultdict(list)
    for e in events:
        if e.other >= 0 and e.other != e.robot:
            by_dir[(e.robot, e.other)].append(e)
    pairs: list[PairedConflict] = []
    for (a, b), evs_a in sorted(by_dir.items()):
        if a > b or (b, a) not in by_dir:
            continue
        xs = sorted(evs_a, key=lambda e: (e.start_tick, e.index))
        ys = sorted(by_dir[(b, a)], key=lambda e: (e.start_tick, e.index))
        i = j = 0
        while i < len(xs) and j < len(ys):
            d = xs[i].start_tick - ys[j].start_tick
            if abs(d) <= tol_ticks:
                pairs.append(PairedConflict(xs[i], ys[j], trial))
                i += 1
                j += 1
            elif d < 0:
                i += 1
            else:
                j += 1
    pairs.sort(key=lambda p: (p.trial, min(p.a.start_tick, p.b.start_tick), p.a.robot))
    return pairs


# -------------------------------------------------------------------- statistics


@dataclass(frozen=True)
class Estimate:
    """A mean with a Student-t confidence interval over ``n`` independent units."""

    mean: float
    lo: float
    hi: float
    sd: float
    n: int

    def to_json(self) -> dict:
        return {"mean": _num(self.mean), "ci": [_num(self.lo), _num(self.hi)],
                "sd": _num(self.sd), "n": self.n}


def _num(v: float) -> float | None:
    """JSON has no NaN/inf: undefined statistics become null."""
    return float(v) if math.isfinite(v) else None


def estimate(values: np.ndarray, clusters: np.ndarray | None = None,
             level: float = CONFIDENCE) -> Estimate:
    """Mean of ``values`` and a t-interval computed over cluster means (for a
    non-negative quantity whose t-interval would reach below 0, the percentile
    bootstrap interval of :func:`ei_coordination.intervals.mean_interval`).

    Samples sharing a cluster id (the two sides of one diagonal-cell conflict) are
    averaged first, so the interval counts independent conflicts, not events.
    """
    from scipy import stats

    v = np.asarray(values, dtype=float)
    if v.size == 0:
        nan = float("nan")
        return Estimate(nan, nan, nan, nan, 0)
    if clusters is not None:
        cl = np.asarray(clusters)
        _, inv = np.unique(cl, return_inverse=True)
        units = np.bincount(inv, weights=v) / np.bincount(inv)
    else:
        units = v
    n = int(units.size)
    mean = float(v.mean())
    if n < 2:
        return Estimate(mean, float("nan"), float("nan"), float("nan"), n)
    sd = float(units.std(ddof=1))
    half = float(stats.t.ppf(0.5 + level / 2, n - 1)) * sd / math.sqrt(n)
    if mean - half < 0 <= float(units.min()):  # a non-negative quantity: keep the bound
        lo, hi, _ = mean_interval(units, level)
        return Estimate(mean, lo, hi, sd, n)
    return Estimate(mean, mean - half, mean + half, sd, n)


@dataclass
class CellSamples:
    """Per-side samples of one ordered cell: a robot using ``own`` against ``other``."""

    own: Method
    other: Method
    i_active: list[float] = field(default_factory=list)
    i_passive: list[float] = field(default_factory=list)
    c: list[float] = field(default_factory=list)
    ei: list[float] = field(default_factory=list)
    conflict: list[int] = field(default_factory=list)

    def add(self, e: ConflictEvent, conflict_id: int) -> None:
        self.i_active.append(e.i_active)
        self.i_passive.append(e.i_passive)
        self.c.append(e.c)
        self.ei.append(e.ei)
        self.conflict.append(conflict_id)

    @property
    def n_events(self) -> int:
        return len(self.ei)

    def array(self, quantity: str) -> np.ndarray:
        return np.asarray(getattr(self, quantity), dtype=float)

    def estimate(self, quantity: str) -> Estimate:
        return estimate(self.array(quantity), np.asarray(self.conflict))

    def to_json(self) -> dict:
        out = {"own": self.own.label, "other": self.other.label, "n_events": self.n_events,
               "n_conflicts": len(set(self.conflict))}
        for q in QUANTITIES:
            out[q] = self.estimate(q).to_json()
        return out


@dataclass(frozen=True)
class PairingSummary:
    """How much of the telemetry the empirical game rests on."""

    n_files: int
    n_lines: int
    n_invalid: int
    n_valid: int
    n_pairs: int
    n_unpaired: int
    tol_ticks: int

    def to_json(self) -> dict:
        return dict(self.__dict__)


def _complete_method_set(counts: dict[tuple[Method, Method], int], min_count: int
                         ) -> tuple[list[Method], list[Method]]:
    """The largest set of methods whose every ordered cell has >= min_count samples.

    A game needs every cell; a method that (nearly) never met another one cannot be in
    it.  Methods are dropped greedily: most deficient cells first, then fewest events.
    """
    present = sorted({m for cell in counts for m in cell})
    kept = list(present)
    dropped: list[Method] = []

    def deficit(m: Method) -> tuple[int, int, int]:
        missing = sum(1 for o in kept if counts.get((m, o), 0) < min_count)
        missing += sum(1 for o in kept if o != m and counts.get((o, m), 0) < min_count)
        total = sum(counts.get((m, o), 0) + counts.get((o, m), 0) for o in kept)
        return missing, -total, int(m)

    while kept and any(counts.get((a, b), 0) < min_count for a in kept for b in kept):
        worst = max(kept, key=deficit)
        kept.remove(worst)
        dropped.append(worst)
    return kept, dropped


@dataclass
class EmpiricalGame:
    """Per-cell statistics of paired conflicts, and the games built from them."""

    methods: tuple[Method, ...]
    cells: dict[tuple[Method, Method], CellSamples]
    pairing: PairingSummary
    dropped: tuple[Method, ...] = ()
    min_count: int = 1

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(m.label for m in self.methods)

    def counts(self) -> np.ndarray:
        """Events per ordered cell (a diagonal conflict gives two)."""
        return np.array([[self.cells[(a, b)].n_events if (a, b) in self.cells else 0
                          for b in self.methods] for a in self.methods], dtype=int)

    def mean_matrix(self, quantity: str) -> np.ndarray:
        """``[i, j]`` = mean of ``quantity`` for a robot using i against j."""
        return np.array([[float(np.mean(self.cells[(a, b)].array(quantity)))
                          for b in self.methods] for a in self.methods])

    def _per_event_mean(self, fn) -> np.ndarray:
        return np.array([[float(np.mean(fn(self.cells[(a, b)])))
                          for b in self.methods] for a in self.methods])

    def ei_game(self) -> gm.MatrixGame:
        """Table III: row payoff -EI of the row robot, column payoff -EI of the column
        robot, using the EI the robots themselves computed (the ``ei`` field)."""
        return gm.MatrixGame.symmetric(-self.mean_matrix("ei"), self.labels)

    def aligned_game(self) -> gm.MatrixGame:
        """Beyond the paper (docs/aei.md): both sides' payoff is minus the pair's total
        EI, -(EI of the row robot + EI of the column robot) in the cell; a common-payoff
        game, so the team's best joint choice is one of its equilibria."""
        ei = self.mean_matrix("ei")
        total = -(ei + ei.T)
        return gm.MatrixGame(total, total.copy(), self.labels, self.labels)

    def recomputed_ei_matrix(self) -> np.ndarray:
        """Mean EI recomputed by eq. (3) from I^a, I^p and C of each event."""
        return self._per_event_mean(lambda s: gm.effectiveness_index(
            s.array("i_active"), s.array("i_passive"), s.array("c")))

    def ei_record_discrepancy(self) -> float:
        """Largest |ei field - eq. (3) from the same event's intervals and C|: checks
        that the telemetry's EI is the paper's (it should be ~0)."""
        worst = 0.0
        for s in self.cells.values():
            rec = gm.effectiveness_index(s.array("i_active"), s.array("i_passive"), s.array("c"))
            worst = max(worst, float(np.max(np.abs(rec - s.array("ei")))))
        return worst

    def payoff_game(self, total_time: float, gain_rate: float = 1.0,
                    cost_weight: float = 1.0) -> gm.MatrixGame:
        """Table II with eq. (5): each side's payoff T [gain(I^p) - C] / (I^a + I^p),
        averaged over the cell's events, with gain(t) = gain_rate * t."""
        gain = gm.linear_gain(gain_rate)
        pay = self._per_event_mean(lambda s: gm.individual_payoff(
            s.array("i_active"), s.array("i_passive"), s.array("c"), total_time, gain,
            cost_weight))
        return gm.MatrixGame.symmetric(pay, self.labels)

    def one_minus_ei_game(self, total_time: float, gain_rate: float = 1.0) -> gm.MatrixGame:
        """T * gain_rate * (1 - EI) per side (eq. (7) scaled back by T and the rate)."""
        return gm.MatrixGame.symmetric(
            total_time * gain_rate * (1.0 - self.recomputed_ei_matrix()), self.labels)

    def team_game(self, total_time: float, gain_rate: float = 1.0,
                  cost_weight: float = 1.0) -> gm.MatrixGame:
        """Table I: K_{i,j} U_{i,j} from the cells' mean I^a, I^p and C (eq. (4))."""
        return gm.team_payoff_game(self.mean_matrix("i_active"), self.mean_matrix("i_passive"),
                                   self.mean_matrix("c"), total_time,
                                   gm.linear_gain(gain_rate), cost_weight, self.labels)

    def payoff_sd(self) -> np.ndarray:
        """Per-cell standard deviation of -EI over events: the payoff noise a learner in
        this cell actually saw.  Cells with one sample take the pooled sd."""
        pooled = np.concatenate([s.array("ei") for s in self.cells.values()])
        fallback = float(pooled.std(ddof=1)) if pooled.size > 1 else 0.0
        out = np.empty((len(self.methods),) * 2)
        for i, a in enumerate(self.methods):
            for j, b in enumerate(self.methods):
                v = self.cells[(a, b)].array("ei")
                out[i, j] = float(v.std(ddof=1)) if v.size > 1 else fallback
        return out

    def cell_rows(self, all_cells: bool = True) -> list[CellSamples]:
        """Cells in method order; with ``all_cells`` also those of dropped methods."""
        keys = sorted(self.cells) if all_cells else [(a, b) for a in self.methods
                                                     for b in self.methods]
        return [self.cells[k] for k in keys]


def collect_pairs(trials: Sequence[TrialEvents], tol_ticks: int = 5) -> list[PairedConflict]:
    """Paired conflicts of every trial; robot ids are matched within a trial only."""
    pairs: list[PairedConflict] = []
    for t, trial in enumerate(trials):
        pairs.extend(pair_events(trial.events, tol_ticks, trial=t))
    return pairs


def build_empirical(trials: Sequence[TrialEvents], tol_ticks: int = 5,
                    min_count: int = 1) -> EmpiricalGame:
    """The empirical game of one or more trials (pairs pooled across trials).

    Raises :class:`EmpiricalError` if there are no paired conflicts, or if no set of
    methods has every cell observed at least ``min_count`` times.
    """
    if min_count < 1:
        raise EmpiricalError(f"min-count must be >= 1, got {min_count}")
    pairs = collect_pairs(trials, tol_ticks)
    n_valid = sum(len(t.events) for t in trials)
    summary = PairingSummary(
        n_files=len(trials), n_lines=sum(t.n_lines for t in trials),
        n_invalid=sum(t.n_invalid for t in trials), n_valid=n_valid, n_pairs=len(pairs),
        n_unpaired=n_valid - 2 * len(pairs), tol_ticks=tol_ticks)
    if not pairs:
        names = ", ".join(t.source for t in trials)
        raise EmpiricalError(
            f"no paired conflicts in {names}: {n_valid} valid events, none whose 'other' "
            f"robot logged a matching event within {tol_ticks} ticks")
    cells: dict[tuple[Method, Method], CellSamples] = {}
    for k, p in enumerate(pairs):
        for own, oth in ((p.a, p.b), (p.b, p.a)):
            key = (own.method, oth.method)
            cells.setdefault(key, CellSamples(*key)).add(own, k)
    counts = {k: s.n_events for k, s in cells.items()}
    kept, dropped = _complete_method_set(counts, min_count)
    if not kept:
        seen = ", ".join(f"{a.label}/{b.label}={n}" for (a, b), n in sorted(counts.items()))
        raise EmpiricalError(
            f"the paired conflicts cover no complete set of method combinations with at "
            f"least {min_count} sample(s) per cell (cells seen: {seen})")
    return EmpiricalGame(tuple(kept), cells, summary, tuple(dropped), min_count)


# -------------------------------------------------------------- Assumption 1 drift


@dataclass(frozen=True)
class HalvesDrift:
    """One method's quantity in the early and late part of a trial."""

    method: Method
    quantity: str
    early: Estimate
    late: Estimate
    diff: float  # late - early
    diff_lo: float
    diff_hi: float
    relative: float  # (late - early) / |early mean|: the change against the early half
    p_value: float  # Welch's t-test of equal means

    def to_json(self) -> dict:
        return {"method": self.method.label, "quantity": self.quantity,
                "early": self.early.to_json(), "late": self.late.to_json(),
                "diff": _num(self.diff), "diff_ci": [_num(self.diff_lo), _num(self.diff_hi)],
                "relative": _num(self.relative), "p_value": _num(self.p_value)}


def _event_values(events: Sequence[ConflictEvent], quantity: str) -> np.ndarray:
    return np.array([getattr(e, quantity) for e in events], dtype=float)


def _welch(a: np.ndarray, b: np.ndarray, level: float = CONFIDENCE
           ) -> tuple[float, float, float, float]:
    """Difference of means b - a, its Welch interval, and the two-sided p-value."""
    from scipy import stats

    nan = float("nan")
    if a.size == 0 or b.size == 0:
        return nan, nan, nan, nan
    diff = float(b.mean() - a.mean())
    if a.size < 2 or b.size < 2:
        return diff, nan, nan, nan
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    se = math.sqrt(va + vb)
    if se == 0.0:
        return diff, diff, diff, (1.0 if diff == 0 else 0.0)
    df = (va + vb) ** 2 / (va ** 2 / (a.size - 1) + vb ** 2 / (b.size - 1))
    half = float(stats.t.ppf(0.5 + level / 2, df)) * se
    p = float(2 * stats.t.sf(abs(diff) / se, df))
    return diff, diff - half, diff + half, p


def halves_drift(trial: TrialEvents, split: float = 0.5) -> list[HalvesDrift]:
    """Early vs late: per own method, I^a, I^p, C and EI of events starting before and
    after ``split`` of the trial's length (all valid events, paired or not, because
    Assumption 1 is about each robot's own conflicts).

    Under Assumption 1 the two halves agree; Section V-D expects I^p to fall late in a
    trial with immobile pucks (the near ones go first) and less so with moving ones.
    """
    if not 0.0 < split < 1.0:
        raise EmpiricalError(f"split must be in (0, 1), got {split}")
    cut = split * trial.end_tick
    out: list[HalvesDrift] = []
    for m in sorted({e.method for e in trial.events}):
        evs = [e for e in trial.events if e.method == m]
        is_early = np.array([e.start_tick < cut for e in evs], dtype=bool)
        for q in QUANTITIES:
            values = _event_values(evs, q)  # one pass over the events per quantity
            a, b = values[is_early], values[~is_early]
            diff, lo, hi, p = _welch(a, b)
            base = float(np.mean(a)) if a.size else float("nan")  # the early half's mean
            rel = diff / abs(base) if base != 0 and math.isfinite(diff) and math.isfinite(base) \
                else float("nan")
            out.append(HalvesDrift(m, q, estimate(a), estimate(b), diff, lo, hi, rel, p))
    return out


@dataclass(frozen=True)
class GroupSizeDrift:
    """One method's quantity across group sizes (one or more trials per size)."""

    method: Method
    quantity: str
    group_sizes: tuple[int, ...]
    estimates: tuple[Estimate, ...]
    relative_range: float  # (max - min) / |mean of the means|

    def to_json(self) -> dict:
        return {"method": self.method.label, "quantity": self.quantity,
                "group_sizes": list(self.group_sizes),
                "estimates": [e.to_json() for e in self.estimates],
                "relative_range": _num(self.relative_range)}


def group_size_drift(trials: Sequence[TrialEvents]) -> list[GroupSizeDrift]:
    """Per method and quantity, the mean at each group size (trials of the same size
    pooled).  Assumption 1 extended across densities would make these equal; the paper's
    premise (no method is best at every group size) says they are not."""
    by_size: dict[int, list[ConflictEvent]] = defaultdict(list)
    for t in trials:
        by_size[t.group_size].extend(t.events)
    sizes = sorted(by_size)
    out: list[GroupSizeDrift] = []
    methods = sorted({e.method for evs in by_size.values() for e in evs})
    for m in methods:
        for q in QUANTITIES:
            gs, ests = [], []
            for n in sizes:
                v = _event_values([e for e in by_size[n] if e.method == m], q)
                if v.size:
                    gs.append(n)
                    ests.append(estimate(v))
            means = np.array([e.mean for e in ests])
            if means.size >= 2 and np.mean(means) != 0:
                rel = float((means.max() - means.min()) / abs(means.mean()))
            else:
                rel = float("nan")
            out.append(GroupSizeDrift(m, q, tuple(gs), tuple(ests), rel))
    return out


# ------------------------------------------------------------ synthetic telemetry


#: A made-up EI table (own method x other's method, Method order) whose symmetric game
#: is Hawk-Dove-like: Aggression wins against a yielding method but two aggressive
#: robots deadlock, so the symmetric equilibrium mixes Noise 0.7 / Aggression 0.3 and
#: Repel is never played.  Tests, docs and scripts/plot_matching.py use it as "an
#: empirical game with a mixed equilibrium".
EXAMPLE_MIXED_EI_TABLE = np.array([[0.30, 0.45, 0.35],
                                   [0.15, 0.80, 0.10],
                                   [0.35, 0.50, 0.40]])


def synthetic_events(ei_table: np.ndarray, n_robots: int = 10, n_rounds: int = 200,
                     seed: int = 0, round_ticks: int = 200, noise: float = 0.1,
                     fuel_weight: float = 0.0, fuel_per_tick: float = 0.01,
                     drift: float = 0.0, jitter: int = 3, method_probs=None,
                     unknown_other: float = 0.0, dt: float = 0.1) -> list[dict]:
    """Events lines (dicts in the ``ei-forage sim --events`` format) of a made-up trial
    whose per-cell mean EI is close to ``ei_table[own, other]`` (methods in
    :class:`Method` order), to exercise this analysis without a simulator.

    Every round of ``round_ticks`` ticks pairs all robots at random (one is left out
    when ``n_robots`` is odd); each picks a method from ``method_probs`` (uniform by
    default).  A robot's active interval is chosen so that (I^a + C) / round = the
    table's EI, with multiplicative log-normal ``noise``; I^p runs to the robot's next
    conflict, so every robot's timeline is consistent.  The second robot of a pair
    starts up to ``jitter`` ticks late.  ``drift`` scales active intervals by
    (1 + drift * progress) over the trial, breaking Assumption 1 on purpose;
    ``unknown_other`` is the fraction of events logged with other = -1.
    """
    table = np.asarray(ei_table, dtype=float)
    k = len(Method)
    if table.shape != (k, k):
        raise EmpiricalError(f"ei_table must be {k}x{k} (methods {[m.label for m in Method]})")
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)))
    probs = np.full(k, 1.0 / k) if method_probs is None else np.asarray(method_probs, float)
    open_events: dict[int, dict] = {}
    counts = [0] * n_robots
    out: list[dict] = []

    def close(ev: dict, next_start: int) -> None:
        ev["next_start_tick"] = max(next_start, ev["active_end_tick"] + 1)
        ia = (ev["active_end_tick"] - ev["start_tick"]) * dt
        ip = (ev["next_start_tick"] - ev["active_end_tick"]) * dt
        ev["i_active"], ev["i_passive"] = ia, ip
        ev["ei"] = (ia + ev["c"]) / (ia + ip)
        ev["reward"] = -ev["ei"]
        out.append(ev)

    for r in range(n_rounds):
        base = (r + 1) * round_ticks
        order = rng.permutation(n_robots)
        methods = rng.choice(k, size=n_robots, p=probs)
        scale = 1.0 + drift * r / max(1, n_rounds - 1)
        for a, b in zip(order[0::2], order[1::2]):
            starts = {int(a): base, int(b): base + int(rng.integers(0, jitter + 1))}
            for me, other in ((int(a), int(b)), (int(b), int(a))):
                if me in open_events:
                    close(open_events.pop(me), starts[me])
                target = table[methods[me], methods[other]] * scale
                ticks = target * round_ticks * float(np.exp(noise * rng.standard_normal()))
                ticks = int(np.clip(round(ticks), 1, round_ticks - jitter - 2))
                fuel = fuel_per_tick * ticks
                c = fuel_weight * fuel
                ticks = max(1, ticks - int(round(c / dt)))  # keep (I^a + C) near the target
                oth = -1 if rng.random() < unknown_other else other
                open_events[me] = {
                    "robot": me, "index": counts[me], "method": Method(methods[me]).label,
                    "other": oth, "start_tick": starts[me],
                    "active_end_tick": starts[me] + ticks, "start_s": starts[me] * dt,
                    "fuel": fuel, "c": c, "q": {}, "selector": "synthetic"}
                counts[me] += 1
    end = (n_rounds + 1) * round_ticks
    for me in sorted(open_events):
        close(open_events[me], end)
    out.sort(key=lambda e: (e["start_tick"], e["robot"]))
    return out


def write_events(path: str | Path, events: Iterable[dict]) -> Path:
    """Write event dicts as JSON lines (the events file format)."""
    p = Path(path)
    with p.open("w") as fh:
        for e in events:
            fh.write(json.dumps(e) + "\n")
    return p
