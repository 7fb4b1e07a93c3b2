"""Matrix games of Section V of the paper: equilibria, Hicks optimality, eqs. (4)-(8).

Section V reduces a spatial conflict between two robots, under Assumption 1, to a matrix
game.  This module is the pure algebra of that reduction:

* :class:`MatrixGame`, a bimatrix game (row and column payoff matrices, labelled
  strategies), validated on construction so that a bad matrix fails with one clear
  :class:`GameError` instead of deep inside a solver;
* :func:`equilibria`, *all* Nash equilibria (pure and mixed), computed by nashpy's
  support enumeration or vertex enumeration (not a solver of ours), deduplicated and
  re-checked as best responses with a tolerance, because nashpy compares floats exactly;
* :func:`hicks_optimal`, the equilibrium with the largest payoff sum, the one the paper
  needs the robots to reach for "minimising own EI" to mean "maximising group utility";
* the paper's payoff algebra: eq. (3) (:func:`effectiveness_index`), eq. (4)
  (:func:`team_utility`), the conflict count K = T / (I^a + I^p)
  (:func:`conflict_count`) and eq. (5) (:func:`individual_payoff`), whose identity with
  1 - EI under a linear gain (eqs. (6)-(8)) is :func:`payoff_minus_scaled_one_minus_ei`.

Nothing here knows about events or robots; :mod:`ei_sim.experiments.game.empirical` turns a
trial's telemetry into the arrays these functions take.
"""

from __future__ import annotations

import csv
import io
import json
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Sequence

import numpy as np

from ei_coordination.config import ConfigError, read_bounded_text
from ei_coordination.ei import ei_formula

#: Probabilities within this of each other are the same equilibrium (deduplication).
DEDUP_TOL = 1e-7
#: Slack allowed when re-checking that each strategy is a best response.
BR_TOL = 1e-9


class GameError(ValueError):
    """A matrix or game file that cannot be a finite bimatrix game (bad user input)."""


# --------------------------------------------------------------------------- games


#: payoffs beyond this magnitude overflow the solvers' linear programs
MAX_PAYOFF = 1e12
#: strategies a side.  All equilibria are enumerated (support and vertex enumeration);
#: both are exponential in the strategies: on random payoffs here 8 x 8 took 6.8 s, 9 x 9
#: 13.5 s and 10 x 10 over 100 s (found by scripts/fuzz.py), so 8 is the limit
MAX_STRATEGIES = 8


def _as_matrix(data: object, name: str) -> np.ndarray:
    """A 2-D finite float array from nested lists, or a GameError saying what is wrong."""
    if isinstance(data, np.ndarray):
        rows = data.tolist()
    else:
        rows = data
    if not isinstance(rows, (list, tuple)) or len(rows) == 0:
        raise GameError(f"{name} payoff matrix must be a non-empty list of rows")
    if len(rows) > MAX_STRATEGIES or any(isinstance(r, (list, tuple)) and len(r) > MAX_STRATEGIES
                                         for r in rows):
        raise GameError(f"{name} payoff matrix: at most {MAX_STRATEGIES} strategies a side "
                        "(the equilibrium search is exponential in the strategies)")
    width = None
    out: list[list[float]] = []
    for r, row in enumerate(rows):
        if not isinstance(row, (list, tuple)) or len(row) == 0:
            raise GameError(f"{name} payoff matrix row {r} is not a non-empty list of numbers")
        if width is None:
            width = len(row)
        elif len(row) != width:
            raise GameError(f"{name} payoff matrix is not rectangular: row 0 has {width} "
                            f"entries, row {r} has {len(row)}")
        vals: list[float] = []
        for c, v in enumerate(row):
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise GameError(f"{name} payoff matrix entry [{r}][{c}] = {v!r} is not a number")
            if not math.isfinite(float(v)):
                raise GameError(f"{name} payoff matrix entry [{r}][{c}] = {v!r} is not finite")
            if abs(float(v)) > MAX_PAYOFF:
                raise GameError(f"{name} payoff matrix entry [{r}][{c}] = {float(v):g} is beyond "
                                f"+-{MAX_PAYOFF:g} (the solvers' linear programs overflow)")
            vals.append(float(v))
        out.append(vals)
    return np.array(out, dtype=float)


@dataclass(frozen=True)
class MatrixGame:
    """A finite two-player game in normal form: ``row[i, j]``, ``col[i, j]`` are the
    payoffs to the row and column player when row plays i and column plays j.

    Frozen and validated: the solvers and the matching simulation rely on rectangular,
    finite matrices of the same shape, so any violation is caught here, once.
    """

    row: np.ndarray
    col: np.ndarray
    row_labels: tuple[str, ...] = ()
    col_labels: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        a = _as_matrix(self.row, "row")
        b = _as_matrix(self.col, "column")
        if a.shape != b.shape:
            raise GameError(f"row payoffs are {a.shape[0]}x{a.shape[1]} but column payoffs are "
                            f"{b.shape[0]}x{b.shape[1]}; they must have the same shape")
        m, n = a.shape
        rl = tuple(self.row_labels) or tuple(f"r{i}" for i in range(m))
        cl = tuple(self.col_labels) or tuple(f"c{j}" for j in range(n))
        if len(rl) != m or len(cl) != n:
            raise GameError(f"labels do not match the {m}x{n} matrix ({len(rl)} row labels, "
                            f"{len(cl)} column labels)")
        a.setflags(write=False)
        b.setflags(write=False)
        object.__setattr__(self, "row", a)
        object.__setattr__(self, "col", b)
        object.__setattr__(self, "row_labels", tuple(str(x) for x in rl))
        object.__setattr__(self, "col_labels", tuple(str(x) for x in cl))

    @classmethod
    def symmetric(cls, a: object, labels: Sequence[str] = ()) -> "MatrixGame":
        """The symmetric game whose row payoffs are ``a`` and column payoffs ``a.T``.

        This is the form of an anonymous game: a player's payoff depends on its own
        strategy and the opponent's, not on which seat it sits in.
        """
        m = _as_matrix(a, "row")
        return cls(m, m.T.copy(), tuple(labels), tuple(labels))

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.row.shape[0]), int(self.row.shape[1]))

    def is_symmetric(self, tol: float = 1e-12) -> bool:
        """Square with ``col == row.T`` (the same payoff in either seat)."""
        m, n = self.shape
        return m == n and bool(np.allclose(self.col, self.row.T, rtol=0.0, atol=tol))

    def expected_payoffs(self, x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
        """Expected (row, column) payoffs of mixed strategies x (row) and y (column)."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        return float(x @ self.row @ y), float(x @ self.col @ y)

    def to_json(self) -> dict:
        return {"row": self.row.tolist(), "col": self.col.tolist(),
                "row_labels": list(self.row_labels), "col_labels": list(self.col_labels)}


def game_from_json(obj: object) -> MatrixGame:
    """A game from ``{"row": [[...]], "col": [[...]]}`` (optional ``"labels"``, or
    ``"row_labels"``/``"col_labels"``).  Without ``"col"`` the game is symmetric
    (column payoffs = row payoffs transposed)."""
    if not isinstance(obj, dict):
        raise GameError('a JSON game must be an object {"row": [[...]], "col": [[...]]}')
    if "row" not in obj:
        raise GameError('a JSON game needs a "row" payoff matrix')
    labels = obj.get("labels", ())
    rl = obj.get("row_labels", labels) or ()
    cl = obj.get("col_labels", labels) or ()
    for name, lab in (("row_labels", rl), ("col_labels", cl)):
        if not isinstance(lab, (list, tuple)):
            raise GameError(f"{name} must be a list of strings")
    if "col" not in obj or obj["col"] is None:
        row = _as_matrix(obj["row"], "row")
        return MatrixGame(row, row.T.copy(), tuple(rl), tuple(cl or rl))
    return MatrixGame(obj["row"], obj["col"], tuple(rl), tuple(cl))


def _parse_csv_block(lines: list[list[str]], what: str, first_line: int) -> list[list[float]]:
    rows: list[list[float]] = []
    for k, cells in enumerate(lines):
        vals = []
        for c, cell in enumerate(cells):
            try:
                vals.append(float(cell))
            except ValueError:
                raise GameError(f"{what}: line {first_line + k}, column {c + 1}: "
                                f"{cell.strip()!r} is not a number") from None
        rows.append(vals)
    return rows


def game_from_csv(text: str) -> MatrixGame:
    """A game from CSV text: the row player's matrix, a blank line, then the column
    player's matrix.  A single block is a symmetric game (column = row transposed).
    Lines starting with ``#`` are comments.  No header row (labels come from JSON)."""
    blocks: list[tuple[int, list[list[str]]]] = []
    current: list[list[str]] = []
    start = 1
    for lineno, raw in enumerate(io.StringIO(text), start=1):
        line = raw.strip()
        if line.startswith("#"):
            continue
        if not line:
            if current:
                blocks.append((start, current))
                current = []
            continue
        if not current:
            start = lineno
        current.append([c for c in next(csv.reader([line]))])
    if current:
        blocks.append((start, current))
    if not blocks:
        raise GameError("CSV game file is empty")
    if len(blocks) > 2:
        raise GameError(f"CSV game file has {len(blocks)} blocks; expected the row matrix, "
                        "a blank line, then the column matrix (or one block: symmetric)")
    row = _parse_csv_block(blocks[0][1], "row matrix", blocks[0][0])
    if len(blocks) == 1:
        r = _as_matrix(row, "row")
        return MatrixGame(r, r.T.copy())
    col = _parse_csv_block(blocks[1][1], "column matrix", blocks[1][0])
    return MatrixGame(row, col)


def parse_json(text: str, where: str, error: type[Exception], wording: str = "invalid JSON"):
    """``json.loads`` whose failures (bad syntax, nesting too deep) are one line raised as
    ``error``: ``{where}: {wording} (...)``."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise error(f"{where}: {wording} ({exc.msg} at line {exc.lineno})") from None
    except RecursionError:
        raise error(f"{where}: {wording} (nested too deeply)") from None


def load_game(path: str | Path) -> MatrixGame:
    """Read a user's game file: JSON (``.json`` or text starting with ``{``) or CSV."""
    p = Path(path)
    try:
        text = read_bounded_text(p, "game file")
    except ConfigError as exc:
        raise GameError(str(exc)) from None
    if p.suffix.lower() == ".json" or text.lstrip().startswith("{"):
        return game_from_json(parse_json(text, str(p), GameError))
    return game_from_csv(text)


# ------------------------------------------------------------------- equilibria


@dataclass(frozen=True)
class Equilibrium:
    """One Nash equilibrium: mixed strategies of both players and their payoffs."""

    row: np.ndarray
    col: np.ndarray
    payoffs: tuple[float, float]

    @property
    def is_pure(self) -> bool:
        return bool(np.max(self.row) > 1 - DEDUP_TOL and np.max(self.col) > 1 - DEDUP_TOL)

    @property
    def is_symmetric(self) -> bool:
        """Both players use the same mixture (meaningful in a symmetric game)."""
        return self.row.shape == self.col.shape and bool(
            np.max(np.abs(self.row - self.col)) < 1e-6)

    @property
    def welfare(self) -> float:
        """Sum of the two payoffs: the quantity Hicks optimality maximises."""
        return self.payoffs[0] + self.payoffs[1]

    def to_json(self) -> dict:
        return {"row": [float(v) for v in self.row], "col": [float(v) for v in self.col],
                "payoffs": [float(self.payoffs[0]), float(self.payoffs[1])],
                "pure": self.is_pure}


def _clean(p: np.ndarray) -> np.ndarray:
    """Clip solver round-off (tiny negatives, sums of 1 +- eps) to a probability vector."""
    p = np.clip(np.asarray(p, dtype=float), 0.0, None)
    p[p < 1e-12] = 0.0
    return p / p.sum()


def is_equilibrium(game: MatrixGame, x: np.ndarray, y: np.ndarray, tol: float = BR_TOL) -> bool:
    """Neither player gains more than ``tol`` (scaled by the payoff range) by deviating."""
    scale = max(1.0, float(np.ptp(game.row)), float(np.ptp(game.col)))
    u_row = game.row @ y
    u_col = x @ game.col
    return bool(u_row.max() - x @ u_row <= tol * scale and u_col.max() - u_col @ y <= tol * scale)


def _normalised(u: np.ndarray) -> np.ndarray:
    """u mapped affinely onto [1, 2]: the same equilibria (a positive affine map of one
    player's payoffs changes none), strictly positive for vertex enumeration, and on a
    common scale so the solvers' float comparisons behave alike for every game."""
    span = float(np.ptp(u))
    return 1.0 + (u - u.min()) / span if span > 0 else np.ones_like(u)


def _nashpy_pairs(game: MatrixGame, method: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """Raw strategy pairs from nashpy's support or vertex enumeration."""
    import nashpy  # solver dependency, kept local so importing this module stays cheap

    a, b = _normalised(game.row), _normalised(game.col)
    with warnings.catch_warnings():
        # nashpy warns "degenerate" whenever it returns an even count, which also happens
        # when round-off makes it miss one; degeneracy is judged below instead.
        warnings.simplefilter("ignore", RuntimeWarning)
        if method == "vertex" and min(game.shape) > 1:
            pairs = nashpy.Game(a, b).vertex_enumeration()
        else:
            # non_degenerate=False also tries supports of unequal size, which degenerate
            # games (ties, weakly dominated strategies) need.  (Vertex enumeration needs
            # two strategies a side; support enumeration handles 1 x n.)
            pairs = nashpy.Game(a, b).support_enumeration(non_degenerate=False)
        return [(np.asarray(r, dtype=float), np.asarray(c, dtype=float)) for r, c in pairs]


@dataclass(frozen=True)
class EquilibriumSet:
    """All equilibria nashpy found, plus whether the game looked degenerate."""

    equilibria: tuple[Equilibrium, ...]
    method: str
    degenerate: bool = False
    notes: tuple[str, ...] = field(default=())

    def __iter__(self):
        return iter(self.equilibria)

    def __len__(self) -> int:
        return len(self.equilibria)

    def __getitem__(self, i: int) -> Equilibrium:
        return self.equilibria[i]


def _has_extra_best_responses(game: MatrixGame, e: Equilibrium) -> bool:
    """More pure best responses than support size: the mark of a degenerate game."""
    scale = max(1.0, float(np.ptp(game.row)), float(np.ptp(game.col)))
    u_row, u_col = game.row @ e.col, e.row @ game.col
    n_br_row = int(np.sum(u_row >= u_row.max() - 1e-9 * scale))
    n_br_col = int(np.sum(u_col >= u_col.max() - 1e-9 * scale))
    return n_br_row > int(np.sum(e.col > 0)) or n_br_col > int(np.sum(e.row > 0))


METHODS = ("both", "support", "vertex")
#: Beyond this many strategies a side, support enumeration (2^m x 2^n supports) is skipped.
MAX_SUPPORT_STRATEGIES = 8


def equilibria(game: MatrixGame, method: str = "both") -> EquilibriumSet:
    """All Nash equilibria of ``game`` (pure and mixed), by nashpy.

    ``method``: ``"support"`` (support enumeration), ``"vertex"`` (vertex enumeration of
    the best-response polytopes) or ``"both"`` (default: the union of the two).  The
    union is the default because nashpy tests its candidates with exact float
    comparisons, and each algorithm occasionally drops a genuine equilibrium of a game
    with non-integer payoffs (an empirical game) to round-off; every candidate is
    re-verified here with a tolerance, so the union adds no false ones.  Payoffs are
    normalised per player first (which changes no equilibrium).  Results are cleaned of
    round-off, deduplicated and sorted (pure first, then larger payoff sum).

    A nondegenerate game has an odd number of equilibria.  ``degenerate`` is set when
    the count is even or an equilibrium has more pure best responses than its support
    size; the list may then hold only extreme points of continua of equilibria.
    """
    if method not in METHODS:
        raise GameError(f"unknown equilibrium method {method!r}; expected one of "
                        f"{', '.join(METHODS)}")
    algos = ("support", "vertex") if method == "both" else (method,)
    notes: list[str] = []
    if max(game.shape) > MAX_SUPPORT_STRATEGIES and "support" in algos:
        if method == "support":
            raise GameError(f"support enumeration tries 2^m x 2^n supports: impractical for a "
                            f"{game.shape[0]}x{game.shape[1]} game (more than "
                            f"{MAX_SUPPORT_STRATEGIES} strategies a side); use vertex")
        algos = ("vertex",)
        notes.append("game too large for support enumeration; vertex enumeration only")
    found: list[Equilibrium] = []
    per_algo: dict[str, int] = {}
    for algo in algos:
        n_ok = 0
        for r, c in _nashpy_pairs(game, algo):
            if not (np.all(np.isfinite(r)) and np.all(np.isfinite(c))) or \
                    r.sum() <= 0 or c.sum() <= 0:
                continue
            x, y = _clean(r), _clean(c)
            if not is_equilibrium(game, x, y):
                continue
            n_ok += 1
            if any(np.max(np.abs(x - e.row)) < DEDUP_TOL and
                   np.max(np.abs(y - e.col)) < DEDUP_TOL for e in found):
                continue
            found.append(Equilibrium(x, y, game.expected_payoffs(x, y)))
        per_algo[algo] = n_ok
    if not found:
        # Nash's theorem guarantees one; only numerical trouble gets here.
        notes.append(f"nashpy ({method}) found no equilibrium (numerical trouble)")
    degenerate = len(found) % 2 == 0 or any(_has_extra_best_responses(game, e) for e in found)
    if degenerate:
        notes.append("the game is degenerate (ties in payoffs): equilibria may form "
                     "continua, of which only extreme points are listed")
    if len(per_algo) == 2 and len(set(per_algo.values())) > 1 and not degenerate:
        notes.append("support and vertex enumeration disagreed ("
                     + ", ".join(f"{k} {v}" for k, v in per_algo.items())
                     + "); the union is listed")
    found.sort(key=lambda e: (not e.is_pure, -round(e.welfare, 12),
                              tuple(-e.row), tuple(-e.col)))
    return EquilibriumSet(tuple(found), method, degenerate, tuple(notes))


def hicks_optimal(eqs: Iterable[Equilibrium], tol: float = 1e-9) -> list[int]:
    """Indices of the equilibria with the largest payoff sum (usually one; ties kept)."""
    eqs = list(eqs)
    if not eqs:
        return []
    best = max(e.welfare for e in eqs)
    scale = max(1.0, abs(best))
    return [i for i, e in enumerate(eqs) if e.welfare >= best - tol * scale]


def symmetric_equilibria(eqs: Iterable[Equilibrium]) -> list[Equilibrium]:
    """The equilibria in which both players mix the same way.

    In a symmetric game played by one anonymous population, these are the only
    equilibria a population state can be: every agent meets the same opponent mixture.
    """
    return [e for e in eqs if e.is_symmetric]


def pure_strategy_profiles(game: MatrixGame) -> list[tuple[int, int]]:
    """All pure (i, j) profiles that are equilibria: a direct check, used to cross-check
    the nashpy enumeration on pure games."""
    out = []
    for i in range(game.shape[0]):
        for j in range(game.shape[1]):
            if game.row[i, j] >= game.row[:, j].max() - BR_TOL and \
                    game.col[i, j] >= game.col[i, :].max() - BR_TOL:
                out.append((i, j))
    return out


def dominant_strategies(game: MatrixGame) -> tuple[int | None, int | None]:
    """The strictly dominant strategy of the row and column player, if any."""
    def dom(u: np.ndarray) -> int | None:
        for i in range(u.shape[0]):
            others = np.delete(u, i, axis=0)
            if others.size == 0 or np.all(u[i] > others):
                return i
        return None
    return dom(game.row), dom(game.col.T)


# ----------------------------------------------------- the paper's payoff algebra


def linear_gain(rate: float) -> Callable[[np.ndarray], np.ndarray]:
    """gain(t) = rate * t: the gain of t seconds of task execution, eq. (5)'s example."""
    if not math.isfinite(rate) or rate <= 0:
        raise GameError(f"gain rate must be a positive number, got {rate}")
    return lambda t: rate * np.asarray(t, dtype=float)


def effectiveness_index(i_active, i_passive, c):
    """Eq. (3): EI = (I^a + C) / (I^a + I^p), elementwise (:func:`ei_coordination.ei.ei_formula`)."""
    return ei_formula(np.asarray(i_active, dtype=float), np.asarray(i_passive, dtype=float),
                      np.asarray(c, dtype=float))


def conflict_count(total_time: float, i_active, i_passive):
    """K = T / (I^a + I^p): conflicts of a fixed-length cycle that fit in the task time
    (Section V-B; the paper's K_{i,j})."""
    return total_time / (np.asarray(i_active, dtype=float) + np.asarray(i_passive, dtype=float))


def individual_utility(i_passive, c, gain: Callable, cost_weight: float = 1.0):
    """u_k(alpha) = gain(I^p) - C (Section V-B), with C expressed in gain units by
    ``cost_weight`` (EI's C is in seconds-equivalent; gain is in task units)."""
    return gain(i_passive) - cost_weight * np.asarray(c, dtype=float)


def team_utility(i_passive_1, c_1, i_passive_2, c_2, gain: Callable, cost_weight: float = 1.0):
    """Eq. (4): U = [gain(I^p_1) + gain(I^p_2)] - [C_1 + C_2]."""
    return (individual_utility(i_passive_1, c_1, gain, cost_weight)
            + individual_utility(i_passive_2, c_2, gain, cost_weight))


def individual_payoff(i_active, i_passive, c, total_time: float, gain: Callable,
                      cost_weight: float = 1.0):
    """Left side of eq. (5): T [gain(I^p) - c] / (I^a + I^p), the robot's payoff over the
    whole task when every conflict costs the same (Assumption 1): K conflicts of u each."""
    return conflict_count(total_time, i_active, i_passive) * individual_utility(
        i_passive, c, gain, cost_weight)


def payoff_minus_scaled_one_minus_ei(i_active, i_passive, c, total_time: float, rate: float,
                                     cost_weight: float):
    """Eq. (5) payoff minus T * rate * (1 - EI), elementwise.

    Eqs. (6)-(7) say that with gain(t) = rate * t the payoff is T * rate * (1 - EI) when
    the cost is measured in the gain's units (cost_weight == rate); the algebra leaves a
    remainder T * (rate - cost_weight) * C / (I^a + I^p) otherwise, which this returns
    so callers (and tests) can see that the identity is exact only then.
    """
    pay = individual_payoff(i_active, i_passive, c, total_time, linear_gain(rate), cost_weight)
    return pay - total_time * rate * (1.0 - effectiveness_index(i_active, i_passive, c))


def ei_payoff_remainder(i_active, i_passive, c, total_time: float, rate: float,
                        cost_weight: float):
    """The closed form of that remainder: T (rate - cost_weight) C / (I^a + I^p)."""
    return total_time * (rate - cost_weight) * np.asarray(c, dtype=float) / (
        np.asarray(i_active, dtype=float) + np.asarray(i_passive, dtype=float))


def team_payoff_game(i_active: np.ndarray, i_passive: np.ndarray, c: np.ndarray,
                     total_time: float, gain: Callable, cost_weight: float = 1.0,
                     labels: Sequence[str] = ()) -> MatrixGame:
    """Table I: the team-payoff game K_{i,j} U_{i,j}, a common-payoff game.

    ``i_active[i, j]`` (and the others) are the mean values for a robot that used method
    i against one that used j; the other side of the conflict is entry ``[j, i]``.
    U_{i,j} is eq. (4) over both sides; K_{i,j} = T / (mean cycle of the two sides),
    i.e. the number of conflict cycles a pair using this combination fits into T.
    Both players get K U (Table I's entries are team payoffs), so the game's best cell
    is the team optimum that Hicks optimality of the EI game is meant to reach.
    """
    ia = np.asarray(i_active, dtype=float)
    ip = np.asarray(i_passive, dtype=float)
    cc = np.asarray(c, dtype=float)
    cycle = 0.5 * ((ia + ip) + (ia + ip).T)
    k = total_time / cycle
    u = team_utility(ip, cc, ip.T, cc.T, gain, cost_weight)
    team = k * u
    return MatrixGame(team, team.copy(), tuple(labels), tuple(labels))


def best_cells(payoff: np.ndarray, tol: float = 1e-12) -> list[tuple[int, int]]:
    """The (i, j) cells with the largest entry: the team optimum of a common-payoff game."""
    best = float(np.max(payoff))
    scale = max(1.0, abs(best))
    return [tuple(int(v) for v in ij) for ij in np.argwhere(payoff >= best - tol * scale)]
