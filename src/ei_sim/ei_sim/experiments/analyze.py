"""``ei-forage analyze DIR...``: statistics, Figure-2 plots and a Markdown report.

Reads one or more sweep directories (their ``results.csv``; a partial table from a
sweep still running or killed is fine: a torn last line is ignored), groups the trials
by point (cost scenario, selector, group size), and writes to the output directory:

* ``points.csv``: per point and checkpoint, n, mean deliveries, sd and the 95% t
  confidence interval of the mean;
* ``figures/fig2<panel>_<cost>.png``: one figure per cost scenario in the style of the
  paper's Figure 2 (group size on x, pucks delivered on y, one line per selector with
  95% CI error bars, one panel per checkpoint - 10 and 20 minutes for the paper's
  presets);
* ``report.md``: the plots, the per-point tables, and the paper's claims tested one by
  one with one-tailed Welch t-tests, with the exact commands that produced the data
  and the report.

The report contains no timestamps, so rerunning it on the same table gives the same
file (it can be committed next to the results).
"""

from __future__ import annotations

import csv
import json
import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

from ei_coordination.selectors import registry as selector_registry
from ei_coordination.intervals import mean_interval
from ei_msgs_py.palette import selector_color

from ei_sim.experiments import regime
from ei_sim.experiments.spec import SpecError
from ei_sim.experiments.sweep import (
    FAILURES,
    KEY_COLUMNS,
    META,
    RESULTS,
    read_table,
    trial_key,
)

#: Cost scenario -> (Figure 2 panel, title).
PANELS = {"none": ("a", "no costs"), "known": ("b", "known fuel costs"),
          "unknown": ("c", "unknown (greater) fuel costs")}
DELIVERED = "delivered_at_"


# ------------------------------------------------------------------ loading


@dataclass
class Data:
    """Deduplicated trials of one or more tables, as dicts of column -> text."""

    rows: list[dict[str, str]]
    checkpoints: list[str]  # labels in increasing order ("600", "1200")
    sources: list[Path]
    notes: list[str]
    metas: list[dict]


def results_path(d: Path) -> Path:
    return d if d.suffix == ".csv" else d / RESULTS


def load(dirs: Sequence[Path]) -> Data:
    """Read and merge tables.  A trial present twice (the same table given twice, or
    a table copied into another) counts once; rows of identical key but different
    content are reported, since they would mean a broken determinism contract."""
    rows: dict[tuple, dict[str, str]] = {}
    notes: list[str] = []
    metas: list[dict] = []
    labels: set[str] = set()
    for d in dirs:
        path = results_path(d)
        if not path.is_file():
            raise SpecError(f"no results table at {path}")
        table = read_table(path)
        if table.torn_bytes:
            notes.append(f"{path}: a partial last row ({table.torn_bytes} bytes, a trial being "
                         "written when the sweep stopped) was ignored")
        if table.header is None or not table.rows:
            notes.append(f"{path}: no finished trials")
            continue
        missing = [c for c in KEY_COLUMNS if c not in table.header]
        if missing:
            raise SpecError(f"{path} is not a sweep results table (no column {missing[0]!r})")
        labels |= {c[len(DELIVERED):] for c in table.header if c.startswith(DELIVERED)}
        conflicting = 0
        for r in table.rows:
            row = dict(zip(table.header, r))
            key = trial_key(*(row[c] for c in KEY_COLUMNS))
            if key in rows:
                conflicting += rows[key] != row
                continue
            rows[key] = row
        if conflicting:
            notes.append(f"{path}: {conflicting} trial(s) also present elsewhere with different "
                         "values (the first copy was used)")
        meta_path = (path.parent / META)
        if meta_path.is_file():
            try:
                metas.append(json.loads(meta_path.read_text()))
            except ValueError:
                notes.append(f"{meta_path} is not valid JSON; commands not shown")
        if (path.parent / FAILURES).is_file():
            notes.append(f"{path.parent / FAILURES} lists trials that raised; they have no row")
    if not rows:
        raise SpecError("no finished trials to analyze in " + ", ".join(str(d) for d in dirs))
    order = sorted(rows, key=_sort_key)
    return Data([rows[k] for k in order], sorted(labels, key=float), list(dirs), notes, metas)


def _sort_key(key: tuple) -> tuple:
    robots, selector, cost, seed, chash = key
    return (cost, _sel_rank(selector), int(robots), int(seed), chash)


def _sel_rank(s: str) -> tuple[int, str]:
    """Table order of the selectors (the registry's; unknown names last)."""
    spec = selector_registry.get(s)
    return (spec.order if spec is not None else 1 << 30, s)


def selector_label(name: str, default: str | None = None) -> str:
    """The name figures and tables give a selector (the paper's: EI, ACIM, Repel...)."""
    spec = selector_registry.get(name)
    return spec.label if spec is not None else (name if default is None else default)


# ------------------------------------------------------------------ statistics


@dataclass(frozen=True)
class Stat:
    n: int
    mean: float
    sd: float
    half: float  # half-width of the 95% t confidence interval (nan for n < 2)


def describe(values: Sequence[float]) -> Stat:
    from scipy import stats

    n = len(values)
    if n == 0:  # e.g. a checkpoint that one of several merged tables does not have
        return Stat(0, float("nan"), float("nan"), float("nan"))
    mean = sum(values) / n
    if n < 2:
        return Stat(n, mean, float("nan"), float("nan"))
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))
    half = float(stats.t.ppf(0.975, n - 1)) * sd / math.sqrt(n)
    return Stat(n, mean, sd, half)


def _cell(st: Stat, values: Sequence[float]) -> str:
    """A report cell: the interval the plot's error bar draws (``mean_interval``), as
    mean ± half-width for a t interval, mean [low, high] for a bootstrap one."""
    lo, hi, kind = mean_interval(values)
    if kind == "bootstrap":
        return f"{_f(st.mean, 1)} [{_f(lo, 1)}, {_f(hi, 1)}] ({st.n})"
    return f"{_f(st.mean, 1)} ± {_f(st.half, 1)} ({st.n})"


def welch(a: Sequence[float], b: Sequence[float], alternative: str) -> float:
    """One-tailed Welch t-test p-value of H1 "mean(a) {greater|less} mean(b)".

    scipy returns nan when both samples have zero variance (deliveries saturate at
    the 40 pucks, so this happens); then the difference is certain and p is 0 if it
    lies in H1's direction and 1 otherwise.
    """
    from scipy import stats

    if len(a) < 2 or len(b) < 2:
        return float("nan")
    ma, mb = sum(a) / len(a), sum(b) / len(b)
    if len(set(a)) == 1 and len(set(b)) == 1:
        d = ma - mb if alternative == "greater" else mb - ma
        return 0.0 if d > 0 else 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return float(stats.ttest_ind(a, b, equal_var=False, alternative=alternative).pvalue)


@dataclass(frozen=True)
class Claim:
    """One claim of the paper, tested per group size and checkpoint.

    ``kind`` "better": holds if A is significantly greater than B (H1: A > B).
    ``kind`` "not-worse": holds unless A is significantly less than B (H1: A < B);
    a weaker statement - failing to show a difference is not showing equality - and
    the report says so.  ``b`` may be a tuple: the comparison is then against the one
    of them with the higher mean at that point (the paper's "as good as the best").
    """

    cid: str
    cost: str
    text: str
    a: str
    b: tuple[str, ...]
    kind: str
    pooled: bool = False  # also test over all group sizes together
    beyond: bool = False  # not the paper's: the aligned EI (docs/aei.md)


CLAIMS = (
    Claim("a1", "none", "EI is as good as the best of ACIM and Repel (EI not significantly worse)",
          "ei", ("acim", "repel"), "not-worse"),
    Claim("b1", "known", "EI beats fuel-unaware ACIM", "ei", ("acim-nofuel",), "better"),
    Claim("b2", "known", "EI without fuel in its cost beats fuel-unaware ACIM", "ei-nofuel",
          ("acim-nofuel",), "better"),
    Claim("b3", "known", "fuel-aware ACIM performs well: it beats fuel-unaware ACIM", "acim",
          ("acim-nofuel",), "better"),
    Claim("b4", "known", "EI performs well: not significantly worse than fuel-aware ACIM", "ei",
          ("acim",), "not-worse"),
    Claim("b5", "known", "EI without fuel performs well: not significantly worse than fuel-aware ACIM",
          "ei-nofuel", ("acim",), "not-worse"),
    Claim("c1", "unknown", "EI beats ACIM under unknown costs (paper: one-tailed t-test, p = 0.0027)",
          "ei", ("acim",), "better", pooled=True),
) + tuple(
    # beyond the paper (docs/aei.md): the aligned EI against the paper's learners; the
    # oracle (*: information no robot has) bounds what a better estimate could give
    Claim(f"x{letter}{k}", cost, text, a, b, "better", beyond=True)
    for letter, cost in (("a", "none"), ("b", "known"), ("c", "unknown"))
    for k, (text, a, b) in enumerate((
        ("AEI beats EI", "aei", ("ei",)),
        ("AEI beats ACIM", "aei", ("acim",)),
        ("the AEI oracle* beats EI", "aei-oracle", ("ei",)),
        ("the AEI oracle* beats AEI (what a better estimate could add)", "aei-oracle", ("aei",)),
    ), start=1))


#: a claim's verdict needs at least this many trials (seeds) a point
MIN_TRIALS = 10
#: the equivalence margin of an "as good as" claim: this share of the better mean
EQUIVALENCE_MARGIN = 0.10
#: a cell (cost, group size, checkpoint) where the best fixed method delivers at least
#: this share of the arena's pucks (38 of 40) is a ceiling: nothing can be told apart
#: there, so every table and figure marks it and no claim is counted for or against there
CEILING_SHARE = 0.95
#: the fixed methods whose best mean decides a ceiling
FIXED = ("noise", "aggression", "repel")


def ceilings(groups: dict, checkpoints: Sequence[str]) -> dict[tuple[str, int, str], tuple[str, float]]:
    """The ceiling cells: (cost, robots, checkpoint) -> (the best fixed method, its mean
    deliveries) where that mean reaches :data:`CEILING_SHARE` of the arena's pucks.  In a
    cost scenario with no fixed method among its selectors (the paper's panels (b) and
    (c)) the best selector of the cell stands in for it: where even that one is below the
    ceiling no fixed method is known to reach it."""
    out: dict[tuple[str, int, str], tuple[str, float]] = {}
    for cost in {c for (c, _, _) in groups}:
        total = _total_pucks(groups, cost)
        if not total:
            continue
        present = {s for (c, s, _) in groups if c == cost}
        judges = [s for s in FIXED if s in present] or sorted(present)
        for r in {n for (c, _, n) in groups if c == cost}:
            for cp in checkpoints:
                means = [(_mean(_values(groups[(cost, s, r)], cp)), s) for s in judges
                         if (cost, s, r) in groups and _values(groups[(cost, s, r)], cp)]
                if means and max(means)[0] >= CEILING_SHARE * total:
                    m, sel = max(means)
                    out[(cost, r, cp)] = (sel, m)
    return out


@dataclass(frozen=True)
class Test:
    # (the same shape as records.ConflictEvent's fields to `duplicates`: unrelated records)
    claim: Claim
    checkpoint: str
    robots: str  # a group size, or "all" for the pooled test
    b: str  # the selector actually compared against
    a_stat: Stat
    b_stat: Stat
    p: float
    verdict: str
    #: "as good as" claims: the two one-sided tests' p (equivalence within +-margin)
    tost_p: float = float("nan")
    margin: float = float("nan")
    equivalence: str = ""


def run_tests(groups: dict, checkpoints: Sequence[str], alpha: float) -> list[Test]:
    out: list[Test] = []
    ceiling = ceilings(groups, checkpoints)
    for claim in CLAIMS:
        sizes = sorted({r for (c, s, r) in groups if c == claim.cost and s == claim.a})
        for cp in checkpoints:
            pooled_a: list[float] = []
            pooled_b: list[float] = []
            pooled_bsel: set[str] = set()
            pooled_sizes = 0
            for r in sizes:
                cands = [s for s in claim.b if (claim.cost, s, r) in groups]
                if not cands:
                    continue
                a = _values(groups[(claim.cost, claim.a, r)], cp)
                bsel = max(cands, key=lambda s: (_mean(_values(groups[(claim.cost, s, r)], cp)),
                                                 -claim.b.index(s)))
                b = _values(groups[(claim.cost, bsel, r)], cp)
                # a ceiling is counted neither way, nor pooled (too few or constant trials
                # say so first: a ceiling read from them is no better than a verdict)
                if (claim.cost, r, cp) in ceiling and untestable(a, b) is None:
                    out.append(_ceiling_test(claim, cp, str(r), bsel, a, b, ceiling[(claim.cost, r, cp)]))
                    continue
                out.append(_test(claim, cp, str(r), bsel, a, b, alpha))
                pooled_a += a
                pooled_b += b
                pooled_bsel.add(bsel)
                pooled_sizes += 1
            if claim.pooled and len(pooled_bsel) == 1 and pooled_sizes > 1:
                out.append(_test(claim, cp, "all", pooled_bsel.pop(), pooled_a, pooled_b, alpha))
    return out


def untestable(a: Sequence[float], b: Sequence[float]) -> str | None:
    """Why two samples give no verdict (None: they do): too few trials, or no variance
    in either (a test of two constants says nothing the means do not)."""
    if len(a) < MIN_TRIALS or len(b) < MIN_TRIALS:
        return (f"not tested: {len(a)} and {len(b)} trials; a verdict needs at least "
                f"{MIN_TRIALS} a point")
    if len(set(a)) == 1 and len(set(b)) == 1:
        return (f"not tested: both samples are constant ({_f(a[0], 1)} and {_f(b[0], 1)} in "
                "every trial), no variance to test with")
    return None


def tost(a: Sequence[float], b: Sequence[float], margin: float) -> float:
    """Two one-sided Welch tests of equivalence, H1: |mean a - mean b| < margin; the
    larger of the two p-values (small: equivalent within the margin)."""
    lower = welch([x + margin for x in a], b, "greater")  # H1: a - b > -margin
    upper = welch([x - margin for x in a], b, "less")  # H1: a - b < margin
    return max(lower, upper)


def _test(claim: Claim, cp: str, robots: str, bsel: str, a: list[float], b: list[float],
          alpha: float) -> Test:
    alternative = "greater" if claim.kind == "better" else "less"
    p = welch(a, b, alternative)
    why = untestable(a, b)
    if why is not None:
        verdict = why
    elif claim.kind == "better":
        verdict = "holds" if p < alpha else "does not hold"
    else:
        verdict = "does not hold" if p < alpha else "holds"
    sa, sb = describe(a), describe(b)
    if claim.kind != "not-worse":
        return Test(claim, cp, robots, bsel, sa, sb, p, verdict)
    margin = EQUIVALENCE_MARGIN * max(sa.mean, sb.mean)
    tp = tost(a, b, margin) if why is None else float("nan")
    equivalence = ("not tested" if why is not None else
                   "equivalent" if tp < alpha else "equivalence not shown")
    return Test(claim, cp, robots, bsel, sa, sb, p, verdict, tp, margin, equivalence)


def _ceiling_test(claim: Claim, cp: str, robots: str, bsel: str, a: list[float], b: list[float],
                  best: tuple[str, float]) -> Test:
    """A claim at a ceiling cell: no test, the verdict says why."""
    verdict = (f"ceiling: {selector_label(best[0], best[0])} delivers {_f(best[1], 1)}; "
               "counted neither way")
    return Test(claim, cp, robots, bsel, describe(a), describe(b), float("nan"), verdict,
                equivalence="ceiling" if claim.kind == "not-worse" else "")


def _values(rows: list[dict[str, str]], cp: str) -> list[float]:
    return [float(r[DELIVERED + cp]) for r in rows if r.get(DELIVERED + cp, "") != ""]


def _mean(v: Sequence[float]) -> float:
    return sum(v) / len(v) if v else float("-inf")


def group(rows: Iterable[dict[str, str]]) -> dict[tuple[str, str, int], list[dict[str, str]]]:
    groups: dict[tuple[str, str, int], list[dict[str, str]]] = {}
    for r in rows:
        groups.setdefault((r["cost.scenario"], r["selector"], int(r["robots"])), []).append(r)
    return groups


# ------------------------------------------------------------------ plots


def cp_name(label: str) -> str:
    s = float(label)
    return f"{s / 60:g} min" if s >= 60 and s % 60 == 0 else f"{s:g} s"


def plot_panel(groups: dict, cost: str, checkpoints: Sequence[str], path: Path) -> None:
    """One cost scenario as Figure 2 draws it: deliveries against group size."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    selectors = sorted({s for (c, s, _) in groups if c == cost}, key=_sel_rank)
    sizes = sorted({r for (c, _, r) in groups if c == cost})
    letter, title = PANELS.get(cost, ("?", cost))
    ncols = min(2, len(checkpoints))  # a 2 x 2 grid for four checkpoints: readable at README width
    nrows = math.ceil(len(checkpoints) / ncols)
    fig, grid = plt.subplots(nrows, ncols, figsize=(5.2 * ncols, 4.0 * nrows),
                             sharey=True, squeeze=False)
    for ax in grid.flat[len(checkpoints):]:
        ax.set_visible(False)
    axes = [list(grid.flat[:len(checkpoints)])]
    span = (max(sizes) - min(sizes)) if len(sizes) > 1 else 1.0
    ceiling = ceilings(groups, checkpoints)
    for ax, cp in zip(axes[0], checkpoints):
        for i, sel in enumerate(selectors):
            xs, ys, es = [], [], []
            for r in sizes:
                rows = groups.get((cost, sel, r))
                if not rows:
                    continue
                vals = _values(rows, cp)
                st = describe(vals)
                if st.n == 0:
                    continue
                # a small offset per selector keeps overlapping error bars readable
                xs.append(r + (i - (len(selectors) - 1) / 2) * span * 0.006)
                ys.append(st.mean)
                lo, hi, _ = mean_interval(vals)  # never below 0 (see points.csv)
                es.append((0.0, 0.0) if math.isnan(lo) else (st.mean - lo, hi - st.mean))
            ax.errorbar(xs, ys, yerr=list(zip(*es)) if es else None, marker="o", markersize=4, capsize=3, linewidth=1.3,
                        label=selector_label(sel, sel), color=selector_color(sel))
        marked = [r for r in sizes if (cost, r, cp) in ceiling]
        for k, r in enumerate(marked):  # ceiling cells: shaded, counted for no claim
            ax.axvspan(r - span * 0.03, r + span * 0.03, color="0.85", zorder=0,
                       label=f"ceiling: best fixed method >= {CEILING_SHARE:.0%} of the pucks"
                       if k == 0 else None)
        ax.set_title(f"({letter}) {title}: {cp_name(cp)}")
        ax.set_xlabel("group size (robots)")
        ax.set_xticks(sizes)
        ax.grid(True, alpha=0.3)
    total = _total_pucks(groups, cost)
    for ax in axes[0]:
        if total:
            ax.axhline(total, color="0.5", linestyle="--", linewidth=0.8)
        ax.set_ylim(bottom=0)
    for row in grid:
        row[0].set_ylabel("pucks delivered (mean, 95% CI)" + (f"; dashed: all {total}" if total else ""))
    legend: dict[str, object] = {}  # every panel's entries (a ceiling may shade only some)
    for ax in axes[0]:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            legend.setdefault(lab, h)
    axes[0][-1].legend(list(legend.values()), list(legend), fontsize=8, loc="best")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _total_pucks(groups: dict, cost: str) -> int | None:
    """The arena's pucks (the ceiling every curve runs into), if all trials agree."""
    totals = {int(r["world.stationary_pucks"]) + int(r["world.moving_pucks"])
              for (c, _, _), rows in groups.items() if c == cost for r in rows
              if "world.stationary_pucks" in r and "world.moving_pucks" in r}
    return totals.pop() if len(totals) == 1 else None


# ------------------------------------------------------------------ report


def _f(x: float, digits: int = 2) -> str:
    return "-" if x is None or math.isnan(x) else f"{x:.{digits}f}"


def _p(p: float) -> str:
    if math.isnan(p):
        return "-"
    return f"{p:.2g}" if p < 0.001 else f"{p:.4f}"


def write_points(groups: dict, checkpoints: Sequence[str], path: Path) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["cost", "selector", "robots", "checkpoint_s", "n", "mean", "sd",
                    "ci95_low", "ci95_high", "conflicts_mean", "fuel_spent_mean", "dead_robots_mean",
                    "ceiling"])
        ceiling = ceilings(groups, checkpoints)
        for (c, s, r) in sorted(groups, key=lambda k: (k[0], _sel_rank(k[1]), k[2])):
            rows = groups[(c, s, r)]
            extra = [describe([float(x[m]) for x in rows]).mean
                     for m in ("conflicts", "fuel_spent", "dead_robots")]
            for cp in checkpoints:
                vals = _values(rows, cp)
                st = describe(vals)
                lo, hi, _ = mean_interval(vals)
                w.writerow([c, s, r, cp, st.n, _f(st.mean, 4), _f(st.sd, 4),
                            _f(lo, 4), _f(hi, 4), *(_f(e, 4) for e in extra),
                            int((c, r, cp) in ceiling)])


def report_text(data: Data, groups: dict, tests: list[Test], figures: dict[str, Path], out: Path,
                command: str, alpha: float) -> str:
    lines: list[str] = []
    ceiling = ceilings(groups, data.checkpoints)
    names = [m.get("name", "?") for m in data.metas] or [str(d) for d in data.sources]
    lines += [f"# Figure 2 reproduction: {', '.join(names)}", ""]
    lines += ["Produced by:", "", "```"]
    for m in data.metas:
        for r in m.get("runs", []):
            if r.get("command"):
                lines.append(r["command"])
    lines += [command, "```", ""]

    planned = sum(int(m.get("planned_trials", 0)) for m in data.metas)
    n = len(data.rows)
    status = (f"**partial: {n} of {planned} planned trials**" if planned and n < planned
              else f"{n} trials" + (f" (all {planned} planned)" if planned else ""))
    seeds = sorted({int(r["seed"]) for r in data.rows})
    hashes = sorted({r["config_hash"] for r in data.rows})
    durations = sorted({float(r["duration_s"]) for r in data.rows})
    lines += [f"Data: {status} from {', '.join(f'`{results_path(d)}`' for d in data.sources)}; "
              f"seeds {_ranges(seeds)} (the same seeds at every point: common random numbers); "
              f"trial length {', '.join(f'{d:g}' for d in durations)} s; "
              + _hash_text(data.rows, hashes), ""]
    lines += _sample_warning(data, groups)
    for note in data.notes:
        lines.append(f"- Note: {note}")
    if data.notes:
        lines.append("")

    costs = sorted({c for (c, _, _) in groups}, key=lambda c: list(PANELS).index(c) if c in PANELS else 9)
    for cost in costs:
        letter, title = PANELS.get(cost, ("?", cost))
        lines += [f"## ({letter}) {title} (cost scenario `{cost}`)", ""]
        if cost in figures:
            lines += [f"![Figure 2({letter})]({figures[cost].relative_to(out).as_posix()})", ""]
        sizes = sorted({r for (c, _, r) in groups if c == cost})
        sels = sorted({s for (c, s, _) in groups if c == cost}, key=_sel_rank)
        for cp in data.checkpoints:
            marked = [r for r in sizes if (cost, r, cp) in ceiling]
            lines += [f"Pucks delivered by {cp_name(cp)} ({cp} s): mean ± 95% CI half-width (n); "
                      "mean [low, high] (n) where that interval would reach below 0 (the "
                      "bootstrap interval, the one the plot draws)"
                      + (f"; **ceiling** marks a group size where the best fixed method (in a "
                         f"panel without one, the best selector) delivers {CEILING_SHARE:.0%} of "
                         f"the pucks or more (counted for no claim)" if marked else ""), ""]
            lines.append("| selector | " + " | ".join(f"{r} robots" + (" (**ceiling**)" if r in marked else "")
                                                     for r in sizes) + " |")
            lines.append("| --- |" + " ---: |" * len(sizes))
            for s in sels:
                cells = []
                for r in sizes:
                    st = describe(_values(groups.get((cost, s, r), []), cp))
                    if st.n == 0:
                        cells.append("")
                        continue
                    cells.append(_cell(st, _values(groups.get((cost, s, r), []), cp)))
                lines.append(f"| {selector_label(s, s)} | " + " | ".join(cells) + " |")
            lines.append("")
        for beyond in (False, True):
            lines += _claims_text([t for t in tests if t.claim.cost == cost
                                   and t.claim.beyond == beyond], alpha, beyond)

    lines += ["## How the numbers are computed", "",
              "- Each point is one (cost scenario, selector, group size); its trials are the "
              "sweep's seeds, the same for every point, so seed s starts every selector from the "
              "same robot poses (common random numbers).",
              "- Mean and 95% confidence interval of the mean: Student t with n − 1 degrees of "
              "freedom (`scipy.stats.t`).",
              "- Tests: one-tailed Welch t-tests, `scipy.stats.ttest_ind(a, b, equal_var=False, "
              "alternative=...)`, per group size and checkpoint; claim c1 also pools all group sizes "
              "(our guess at how the paper's single p = 0.0027 was computed; the paper does not say).",
              f"- \"better\" claims (A beats B) hold when p < {alpha:g} for H1: mean A > mean B. "
              f"\"not worse\" claims (A as good as B) hold unless p < {alpha:g} for H1: mean A < mean B; "
              "that is failing to show a difference, not showing equality, and with few trials it "
              "holds easily.",
              "- For a1 B is whichever of ACIM and Repel has the higher mean at that point.",
              f"- A verdict needs at least {MIN_TRIALS} trials a point and samples that vary: "
              "otherwise the claim is \"not tested\", with the reason (the p of two constant "
              "samples, 0 if the difference lies in H1's direction and 1 otherwise, is shown "
              "but is no evidence).",
              f"- \"As good as\" claims also get an equivalence test: two one-sided Welch tests "
              f"(TOST) of |mean A − mean B| < margin, the margin {EQUIVALENCE_MARGIN:.0%} of the "
              f"better of the two means; \"equivalent\" when the larger p is below {alpha:g}.",
              "- points.csv: the 95% interval of a mean is Student t's unless it would reach "
              "below 0 (deliveries are never negative); then the percentile bootstrap interval "
              "(`scipy.stats.bootstrap`, 9,999 resamples, fixed seed).",
              ""]
    return "\n".join(lines)



def _claims_text(ctests: list[Test], alpha: float, beyond: bool) -> list[str]:
    """One cost scenario's tested claims: a line per claim and the table of its tests
    (the paper's claims, or, with ``beyond``, those of the aligned EI)."""
    if not ctests:
        return [] if beyond else ["(No claim of the paper compares the selectors present here.)", ""]
    lines = [("Beyond the paper, the aligned EI (docs/aei.md; * the oracle uses information no "
              "robot has), tested (A against B, one-tailed Welch t-test):") if beyond else
             "Claims of the paper, tested (A against B, one-tailed Welch t-test):", ""]
    for cid in dict.fromkeys(t.claim.cid for t in ctests):
        c = next(t.claim for t in ctests if t.claim.cid == cid)
        ts = [t for t in ctests if t.claim.cid == cid and t.robots != "all"]
        held = sum(t.verdict == "holds" for t in ts)
        untested = sum(t.verdict.startswith("not tested") for t in ts)
        at_ceiling = sum(t.verdict.startswith("ceiling") for t in ts)
        kind = "A > B" if c.kind == "better" else "A not significantly < B"
        extra = f"; {untested} not tested" if untested else ""
        extra += f"; {at_ceiling} at the ceiling, counted neither way" if at_ceiling else ""
        if c.kind == "not-worse":
            eq = sum(t.equivalence == "equivalent" for t in ts)
            extra += (f"; equivalent within ±{EQUIVALENCE_MARGIN:.0%} of the better mean "
                      f"(TOST) at {eq} of {len(ts)}")
        lines.append(f"- **{cid}**: {c.text} ({kind}); holds at {held} of {len(ts)} "
                     f"(group size, checkpoint) pairs at alpha = {alpha:g}{extra}.")
    lines += ["", "| claim | checkpoint | robots | A | mean A | B | mean B | A − B | p | verdict "
              "| equivalence (TOST p, margin) |",
              "| --- | --- | ---: | --- | ---: | --- | ---: | ---: | ---: | --- | --- |"]
    for t in ctests:
        eqv = (f"{t.equivalence} (p = {_p(t.tost_p)}, ±{_f(t.margin)})"
               if t.equivalence and t.equivalence != "not tested" else t.equivalence)
        lines.append(
            f"| {t.claim.cid} | {cp_name(t.checkpoint)} | {t.robots} | "
            f"{selector_label(t.claim.a, t.claim.a)} | {_f(t.a_stat.mean)} | "
            f"{selector_label(t.b, t.b)} | {_f(t.b_stat.mean)} | "
            f"{_f(t.a_stat.mean - t.b_stat.mean)} | {_p(t.p)} | {t.verdict} | {eqv} |")
    lines.append("")
    return lines

def _hash_text(rows: list[dict[str, str]], hashes: list[str]) -> str:
    """The config hashes, and what tells them apart: the hash covers every config field
    but robots, selector, cost scenario and seed, and for ACIM trials the thresholds
    table they use, so ACIM's rows have a hash of their own."""
    sels = {h: sorted({r["selector"] for r in rows if r["config_hash"] == h}, key=_sel_rank)
            for h in hashes}
    what = "; ".join(f"`{h}` ({', '.join(selector_label(s, s) for s in sels[h])})" for h in hashes)
    return (f"config hash{'es' if len(hashes) > 1 else ''} {what}.  A config hash covers "
            "every setting of a trial but its group size, selector, cost scenario and seed "
            "(trials of one hash ran the same world, length and parameters); an ACIM "
            "trial's also covers the thresholds table it used, which is why ACIM's rows "
            "have a hash of their own.")


def _sample_warning(data: Data, groups: dict) -> list[str]:
    """The sweep's own description (a preset says when it is not for conclusions) and a
    warning when points have fewer trials than a verdict needs."""
    out = []
    for m in data.metas:
        if m.get("description"):
            out.append(f"Sweep `{m.get('name', '?')}`: {m['description']}.")
    smallest = min((len(rows) for rows in groups.values()), default=0)
    if smallest < MIN_TRIALS:
        out.append(f"**Warning: some points have only {smallest} trials; a claim gets a verdict "
                   f"only from at least {MIN_TRIALS} trials a point, so those are \"not "
                   "tested\". Not for conclusions.**")
    return out + [""] if out else []


def _ranges(xs: list[int]) -> str:
    """[0,1,2,3,7] -> '0-3, 7' (compact seed lists)."""
    parts: list[str] = []
    i = 0
    while i < len(xs):
        j = i
        while j + 1 < len(xs) and xs[j + 1] == xs[j] + 1:
            j += 1
        parts.append(f"{xs[i]}" if i == j else f"{xs[i]}-{xs[j]}")
        i = j + 1
    return ", ".join(parts)


@dataclass
class Analysis:
    report: Path
    points: Path
    figures: dict[str, Path]
    tests: list[Test]


def analyze_dirs(dirs: Sequence[Path], out: Path, *, command: str, alpha: float = 0.05,
                 plots: bool = True) -> Analysis:
    """Everything ``ei-forage analyze`` does; raises SpecError for unusable input."""
    if not 0 < alpha < 1:
        raise SpecError(f"--alpha must be in (0, 1), got {alpha}")
    data = load([Path(d) for d in dirs])
    groups = group(data.rows)
    for (c, sel, r), rows in sorted(groups.items()):
        hashes = sorted({x["config_hash"] for x in rows})
        if len(hashes) > 1:
            data.notes.append(f"point {c}/{sel}/{r} mixes trials of {len(hashes)} configurations "
                              f"(config hash {', '.join(hashes)}); they are averaged together")
    out.mkdir(parents=True, exist_ok=True)
    figures: dict[str, Path] = {}
    if plots:
        for cost in sorted({c for (c, _, _) in groups}):
            letter = PANELS.get(cost, ("x", cost))[0]
            path = out / "figures" / f"fig2{letter}_{cost}.png"
            plot_panel(groups, cost, data.checkpoints, path)
            figures[cost] = path
    tests = run_tests(groups, data.checkpoints, alpha)
    points = out / "points.csv"
    write_points(groups, data.checkpoints, points)
    report = out / "report.md"
    regime_lines, _ = regime.write_all(groups, out, plots=plots, label=selector_label, rank=_sel_rank)
    report.write_text(report_text(data, groups, tests, figures, out, command, alpha)
                      + "\n" + "\n".join(regime_lines))
    return Analysis(report, points, figures, tests)
