"""The regime of a sweep: how much its robots coordinate, per cost, selector and size.

The paper is about loosely coordinated tasks ("only occasional need for spatial
coordination").  Every results row carries the trial's ``coordination_share`` (the
robots' summed active time over robots x duration), ``reconflict_share`` (events followed
at once by another, I_passive = 0), ``timeout_share`` (events whose method reached its
timeout) and the lock-in's ``decisions_per_robot_min``, ``longest_event_s`` and
``long_event_share``; ``ei-forage analyze`` tabulates their means here (``regime.csv``, a section of
``report.md``) and plots ``coordination_share`` against group size
(``figures/coordination_share.png``).  Rows of sweeps made before these columns existed
are left out, with a note.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Sequence

from ei_sim.world.summary import REGIME_FIELDS

Groups = dict  # (cost, selector, robots) -> rows, as analyze.group makes them


def _values(rows: list[dict[str, str]], field: str) -> list[float]:
    out = []
    for r in rows:
        try:
            v = float(r.get(field, ""))
        except ValueError:
            continue
        if math.isfinite(v):
            out.append(v)
    return out


def table(groups: Groups) -> list[dict]:
    """One row per point with the regime's means (None where the point's rows lack
    them), in the groups' sorted order."""
    out = []
    for (cost, sel, robots), rows in sorted(groups.items(), key=lambda kv: (kv[0][0], kv[0][1], kv[0][2])):
        row = {"cost": cost, "selector": sel, "robots": robots}
        for f in REGIME_FIELDS:
            v = _values(rows, f)
            row[f] = sum(v) / len(v) if v else None
            row[f + "_n"] = len(v)
        out.append(row)
    return out


def write_csv(rows: list[dict], path: Path) -> None:
    cols = ["cost", "selector", "robots"] + [c for f in REGIME_FIELDS for c in (f, f + "_n")]
    with path.open("w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(cols)
        for r in rows:
            w.writerow(["" if r[c] is None else (f"{r[c]:.6f}" if isinstance(r[c], float) else r[c])
                        for c in cols])


def markdown(rows: list[dict], label) -> list[str]:
    """The report's section: mean coordination_share by selector (rows) and size
    (columns), one table per cost scenario; then, where the rows have them, the lock-in's
    decisions per robot-minute the same way."""
    have = [r for r in rows if r["coordination_share"] is not None]
    if not have:
        return ["## The regime", "", "The results have no `coordination_share` column (a sweep made "
                "before 2026-12-20); nothing to tabulate.", ""]
    lines = ["## The regime: how much the robots coordinate", "",
             "Mean `coordination_share` (the robots' summed active time over robots x duration; "
             "the paper's loose coordination is well below 1), then in brackets the share of "
             "events whose method timed out; `regime.csv` has every mean and "
             "`reconflict_share` (events followed at once by another).", ""]
    lines += _tables(have, label, lambda r: f"{r['coordination_share']:.2f} ({r['timeout_share']:.2f})")
    locked = [r for r in have if r["decisions_per_robot_min"] is not None]
    if locked:
        lines += ["## The lock-in: how often the robots decide", "",
                  "Mean `decisions_per_robot_min` (selections, one an event, per robot per "
                  "simulated minute), then in brackets `long_event_share` (the share of "
                  "robot-time inside active intervals over 60 s); `regime.csv` has "
                  "`longest_event_s` too.", ""]
        lines += _tables(locked, label,
                         lambda r: f"{r['decisions_per_robot_min']:.2f} ({r['long_event_share']:.2f})")
    return lines


def _tables(have: list[dict], label, cell) -> list[str]:
    """One Markdown table per cost scenario: selectors by rows, sizes by columns, each
    point's ``cell(row)``."""
    lines = []
    for cost in sorted({r["cost"] for r in have}):
        sizes = sorted({r["robots"] for r in have if r["cost"] == cost})
        sels = list(dict.fromkeys(r["selector"] for r in have if r["cost"] == cost))
        lines += [f"Cost `{cost}`:", "", "| selector | " + " | ".join(str(n) for n in sizes) + " |",
                  "| --- |" + " --- |" * len(sizes)]
        for s in sels:
            cells = []
            for n in sizes:
                r = next((x for x in have if (x["cost"], x["selector"], x["robots"]) == (cost, s, n)), None)
                cells.append("" if r is None else cell(r))
            lines.append(f"| {label(s, s)} | " + " | ".join(cells) + " |")
        lines.append("")
    return lines


def plot(rows: list[dict], path: Path, label, rank) -> None:
    """``coordination_share`` against group size, one panel per cost scenario."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ei_msgs_py.palette import selector_color

    have = [r for r in rows if r["coordination_share"] is not None]
    order = ("none", "known", "unknown")  # Figure 2's panels (a), (b), (c)
    costs = sorted({r["cost"] for r in have}, key=lambda c: (order.index(c) if c in order else 9, c))
    if not costs:
        return
    fig, axes = plt.subplots(1, len(costs), figsize=(5.0 * len(costs), 3.8), squeeze=False, sharey=True)
    for ax, cost in zip(axes[0], costs):
        sels = sorted({r["selector"] for r in have if r["cost"] == cost}, key=rank)
        for s in sels:
            pts = sorted((r["robots"], r["coordination_share"]) for r in have
                         if r["cost"] == cost and r["selector"] == s)
            ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", markersize=4,
                    label=label(s, s), color=selector_color(s))
        ax.axhline(0.5, color="0.5", linestyle="--", linewidth=0.8)
        ax.set_title(f"cost {cost}")
        ax.set_xlabel("group size (robots)")
        ax.set_ylim(0, 1)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="upper left")  # each panel its own selectors
    axes[0][0].set_ylabel("coordination share (mean); dashed: 0.5")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_all(groups: Groups, out: Path, *, plots: bool, label, rank) -> tuple[list[str], Sequence[Path]]:
    """``regime.csv`` (and its figure): returns the report's lines and the files made."""
    rows = table(groups)
    made = [out / "regime.csv"]
    write_csv(rows, made[0])
    if plots:
        fig = out / "figures" / "coordination_share.png"
        plot(rows, fig, label, rank)
        if fig.exists():
            made.append(fig)
    return markdown(rows, label), made
