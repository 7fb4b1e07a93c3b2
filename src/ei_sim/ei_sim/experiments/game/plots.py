"""Rendering for the game analysis (matplotlib, Agg backend).

Kept apart from the analysis so that the pure modules never import matplotlib and the
CLI imports it only when asked to write plots.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from ei_sim.experiments.game.empirical import QUANTITIES, GroupSizeDrift, HalvesDrift
from ei_sim.experiments.game.matching import MatchingResult, SweepRow
from ei_sim.experiments.game.matrix import Equilibrium
from ei_msgs_py.palette import method_color

_LABEL = {"i_active": "I_active (s)", "i_passive": "I_passive (s)", "c": "C", "ei": "EI"}


def _action_color(label: str, index: int) -> str:
    """An action's colour: its method's (the project's palette), else matplotlib's cycle."""
    try:
        return method_color(label)
    except ValueError:
        return f"C{index}"


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _finish(plt, fig, ax, path: str | Path, xlabel: str, ylabel: str, title: str) -> Path:
    """One axes' labels, title and legend, and the figure saved."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    return _save(plt, fig, path)


def _save(plt, fig, path: str | Path) -> Path:
    """Lay out, write the PNG, free the figure."""
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _running_mean(x: np.ndarray) -> np.ndarray:
    return np.cumsum(x, axis=0) / np.arange(1, x.shape[0] + 1)[:, None]


def plot_population(result: MatchingResult, eq: Equilibrium | None, labels_row: Sequence[str],
                    labels_col: Sequence[str], path: str | Path, title: str = "") -> Path:
    """Shares played per round (thin), their running mean (thick) and the equilibrium
    (dashed), one panel per population."""
    plt = _pyplot()
    two = result.mode == "two-population"
    fig, axes = plt.subplots(1, 2 if two else 1, figsize=(11 if two else 6.5, 4), squeeze=False)
    panels = [("row population" if two else "population", result.row_shares, labels_row,
               None if eq is None else eq.row)]
    if two:
        panels.append(("column population", result.col_shares, labels_col,
                       None if eq is None else eq.col))
    t = np.arange(1, result.row_shares.shape[0] + 1)
    start = int(round(len(t) * (1 - result.params.average_fraction)))
    for ax, (name, shares, labels, target) in zip(axes[0], panels):
        run = _running_mean(shares[start:])
        for a, lab in enumerate(labels):
            color = _action_color(lab, a)
            ax.plot(t, shares[:, a], color=color, lw=0.4, alpha=0.35)
            ax.plot(t[start:], run[:, a], color=color, lw=2.0,
                    label=f"{lab} (avg {shares[start:, a].mean():.3f})")
            if target is not None:
                ax.axhline(target[a], color=color, ls="--", lw=1.0)
        ax.axvline(start, color="0.6", lw=0.8, ls=":")
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel("round (every agent matched once)")
        ax.set_ylabel("share of agents playing")
        ax.set_title(name)
        ax.legend(fontsize=8, loc="upper right")
    p = result.params
    fig.suptitle(title or f"{result.mode} matching: M={p.population}, rho={p.rho}, "
                 f"gamma={p.gamma}, beta={p.beta}\ndashed = equilibrium, thick = running "
                 f"mean over the last {p.average_fraction:.0%}", fontsize=9)
    return _save(plt, fig, path)


def plot_phase(result: MatchingResult, eq: Equilibrium | None, path: str | Path,
               action: int = 0, title: str = "") -> Path:
    """Row share against column share of one action (two populations): the cycle the
    populations trace around a mixed equilibrium."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(4.5, 4.5))
    x, y = result.row_shares[:, action], result.col_shares[:, action]
    ax.plot(x, y, lw=0.4, alpha=0.6)
    xa, ya = result.average()
    ax.plot([xa[action]], [ya[action]], "o", color="C3", label="time average")
    if eq is not None:
        ax.plot([eq.row[action]], [eq.col[action]], "x", color="k", ms=10, label="equilibrium")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    return _finish(plt, fig, ax, path, "row population share", "column population share",
                   title or "population state")


def plot_sweep(rows: Sequence[SweepRow], path: str | Path, title: str = "") -> Path:
    """Distance of the time-averaged shares to the nearest equilibrium against beta,
    with the distance exploration alone forces."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 4))
    b = [r.beta for r in rows]
    ax.plot(b, [r.mean for r in rows], "o-", label="mean over seeds")
    ax.plot(b, [r.worst for r in rows], "s:", label="worst seed")
    ax.plot(b, [r.floor for r in rows], "k--", label="exploration floor")
    return _finish(plt, fig, ax, path, "exploration rate beta", "max-norm distance to equilibrium",
                   title or "where population convergence stops")


def plot_halves(drift: Sequence[HalvesDrift], path: str | Path, title: str = "") -> Path:
    """Assumption 1, early vs late: per quantity, each method's mean in both halves with
    95% intervals."""
    plt = _pyplot()
    shown = _varying_quantities(drift)
    fig, axes = plt.subplots(1, len(shown), figsize=(3.2 * len(shown), 3.6), squeeze=False)
    axes = axes[0]
    methods = sorted({d.method for d in drift})
    for ax, q in zip(axes, shown):
        rows = {d.method: d for d in drift if d.quantity == q}
        xs = np.arange(len(methods))
        for k, (half, off) in enumerate((("early", -0.18), ("late", 0.18))):
            ests = [getattr(rows[m], half) for m in methods]
            ax.bar(xs + off, [e.mean for e in ests], width=0.36, yerr=_yerr(ests), capsize=3,
                   label=half, color=f"C{k}")
        ax.set_xticks(xs, [m.label for m in methods])
        ax.set_title(_LABEL[q], fontsize=9)
    axes[0].legend(fontsize=8)
    left_out = [_LABEL[q] for q in QUANTITIES if q not in shown]
    fig.suptitle((title or "Assumption 1: early vs late half of the trial")
                 + (f" ({', '.join(left_out)}: 0 in every event, not drawn)" if left_out else ""),
                 fontsize=9)
    return _save(plt, fig, path)


def _yerr(estimates) -> np.ndarray:
    """Error bars from each estimate's own interval, asymmetric (2, n): a bootstrap interval
    that keeps a duration's bound at 0 is drawn as it is, never mirrored below 0; no bar
    where there is no interval."""
    lo = [e.mean - e.lo if np.isfinite(e.lo) and np.isfinite(e.mean) else 0.0 for e in estimates]
    hi = [e.hi - e.mean if np.isfinite(e.hi) and np.isfinite(e.mean) else 0.0 for e in estimates]
    return np.array([lo, hi])


def _varying_quantities(drift: Sequence[HalvesDrift]) -> list[str]:
    """The quantities to draw: those not 0 in both halves for every method (with no
    costs, C is 0 everywhere and its panel would be empty)."""
    def nonzero(q: str) -> bool:
        return any(abs(getattr(d, half).mean) > 0 for d in drift if d.quantity == q
                   for half in ("early", "late") if np.isfinite(getattr(d, half).mean))

    return [q for q in QUANTITIES if nonzero(q)] or list(QUANTITIES)


def plot_group_size(drift: Sequence[GroupSizeDrift], path: str | Path, title: str = "") -> Path:
    """Assumption 1 across group sizes: each method's mean (95% interval) per size."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(QUANTITIES), figsize=(3.2 * len(QUANTITIES), 3.6))
    for ax, q in zip(axes, QUANTITIES):
        for k, d in enumerate(x for x in drift if x.quantity == q):
            means = [e.mean for e in d.estimates]
            ax.errorbar(d.group_sizes, means, yerr=_yerr(d.estimates), marker="o", capsize=3,
                        label=d.method.label, color=method_color(d.method))
        ax.set_xlabel("group size")
        ax.set_title(_LABEL[q], fontsize=9)
    axes[0].legend(fontsize=8)
    fig.suptitle(title or "Assumption 1 across group sizes", fontsize=9)
    return _save(plt, fig, path)
