#!/usr/bin/env python3
"""The design of docs/where_ei_works.md as a sweep spec: 24 one-factor-at-a-time points
round the default (the default among them) and 24 points of a Latin hypercube over the 14
open factors, each a ``[[variants]]`` block of the spec; 15, 25 and 39 robots, the fixed
methods, EI, RND and AEI, seeds 0-9, 20-minute trials.

Run: ``.venv/bin/python scripts/where_ei_works.py --write-spec docs/results/where_ei_works/spec.toml``
then ``ei-forage sweep docs/results/where_ei_works/spec.toml --out docs/results/where_ei_works``
(resumable with ``--resume``; ``--scheduler`` for a Dask cluster).  The spec is a pure
function of this file: the same design every time.

``--report DIR`` reads the sweep's ``results.csv`` (a partial one too) and writes
``DIR/map.md`` and ``DIR/figures/map.png`` by the rules the page committed before the
runs: per point and size the ratio R = EI / the best fixed method at 20 minutes with its
paired bootstrap interval, the TOST within 10 %, ceilings (the best fixed method at 38 of
40 or more) counted neither way with the 10-minute count beside; the OLS main effects on
log R per size, the factors ranked by their mean absolute coefficient; the region where EI
works at every size.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

#: (config field, default, low, high, kind): kind "lin", "log" (a continuous factor mapped
#: linearly or log-linearly onto [low, high]) or "cat" (low and high are the two levels)
FACTORS = (
    ("robot.event_end", "timeout", "resolved", "timeout", "cat"),
    ("robot.active_until", "manoeuvre", "manoeuvre", "clear", "cat"),
    ("world.home_at", [0.12, 0.12], [0.12, 0.12], [0.5, 0.5], "cat"),
    ("robot.conflict_range", 0.57, 0.54, 0.594, "lin"),
    ("robot.conflict_fov_deg", 90.0, 90.0, 180.0, "cat"),
    ("robot.noise_angle_deg", 90.0, 45.0, 135.0, "lin"),
    ("robot.aggression_backoff_s", 1.5, 0.75, 3.0, "log"),
    ("robot.aggression_backoff_speed", 0.5, 0.25, 1.0, "lin"),
    ("robot.repel_min_distance", 0.3, 0.1, 0.5, "lin"),
    ("robot.repel_max_distance", 1.5, 1.0, 2.0, "lin"),
    ("robot.max_coordination_s", 10.0, 5.0, 20.0, "log"),
    ("learning.rho", 0.8, 0.05, 0.95, "log"),
    ("learning.beta", 0.1, 0.02, 0.2, "log"),
    ("learning.beta_decay_s", 0.0, 0.0, 300.0, "cat"),
)
LHS_POINTS = 24
LHS_SEED = 31


def _level(kind: str, low, high, u: float):
    if kind == "cat":
        return low if u < 0.5 else high
    if kind == "log":
        return round(math.exp(math.log(low) + u * (math.log(high) - math.log(low))), 4)
    return round(low + u * (high - low), 4)


def design() -> list[tuple[str, dict]]:
    """(label, dotted field -> value) of every point: the default, each factor's other
    levels one at a time, then the hypercube's points."""
    from scipy.stats import qmc

    default = {f: d for f, d, *_ in FACTORS}
    points = [("default", dict(default))]
    for f, d, low, high, kind in FACTORS:
        for level, v in (("low", low), ("high", high)):
            if v != d:
                points.append((f"{f}={level}", {**default, f: v}))
    sample = qmc.LatinHypercube(d=len(FACTORS), optimization="random-cd", seed=LHS_SEED).random(LHS_POINTS)
    for i, row in enumerate(sample):
        points.append((f"lhs{i:02d}", {f: _level(kind, low, high, float(u))
                                       for (f, _d, low, high, kind), u in zip(FACTORS, row)}))
    return points


def _toml(v) -> str:
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    return repr(float(v)) if isinstance(v, float) else str(v)


def spec_text() -> str:
    lines = ['# The map of where EI works (docs/where_ei_works.md), written by',
             '# scripts/where_ei_works.py --write-spec: do not edit by hand.',
             'name = "where-ei-works"',
             'description = "Where EI works: 48 points of the open quantities (one factor at a time '
             'round the default, a Latin hypercube), the fixed methods, EI, RND and AEI"',
             'robots = [15, 25, 39]',
             'selectors = ["noise", "aggression", "repel", "ei", "rnd", "aei"]',
             'costs = ["none"]', 'trials = 10', 'duration_s = 1200', 'checkpoints_s = [600, 1200]', '']
    return "\n".join(lines + _variant_blocks(design()))


def _variant_blocks(points: list[tuple[str, dict]]) -> list[str]:
    """The spec's ``[[variants]]`` blocks, one a point, each headed by its label."""
    lines = []
    for label, values in points:
        lines.append(f"[[variants]]  # {label}")
        lines += [f'"{k}" = {_toml(v)}' for k, v in values.items()]
        lines.append("")
    return lines


FIXED = ("noise", "aggression", "repel")
CEILING = 38.0
MARGIN = 0.10
ALPHA = 0.05
SIZES = (15, 25, 39)


def coded(f: str, v) -> float:
    """A factor's level coded to [-1, 1] (categorical: -1 the low level, +1 the high)."""
    _f, _d, low, high, kind = next(x for x in FACTORS if x[0] == f)
    if kind == "cat":
        return 1.0 if str(v) == str(high) else -1.0
    if kind == "log":
        lo, hi, x = math.log(low), math.log(high), math.log(float(v))
    else:
        lo, hi, x = float(low), float(high), float(v)
    return 2.0 * (x - lo) / (hi - lo) - 1.0


def labels_of(text: str, points: list[tuple[str, dict]]) -> dict[str, tuple[str, dict]]:
    """config hash -> (label, values) of each variant of the spec ``text`` written from
    ``points`` (in order)."""
    from ei_sim.experiments.spec import parse_spec

    spec = parse_spec(text, source="where_ei_works.py")
    return {v.config_hash: (name, values) for (name, values), v in zip(points, spec.variants)}


def cells(rows: list[dict[str, str]], label: dict | None = None, learner: str = "ei") -> list[dict]:
    """One record per (point, size): the labels of the design, R (``learner``'s deliveries
    over the best fixed method's; EI's by default) and its interval, the TOST, the
    ceiling; from the sweep's rows (a point is its config hash)."""
    import numpy as np
    from scipy import stats

    from ei_sim.experiments.analyze import tost

    if label is None:
        label = labels_of(spec_text(), design())
    by: dict[tuple, dict[str, dict[int, tuple[int, int]]]] = {}
    for r in rows:
        key = (r["config_hash"], int(r["robots"]))
        by.setdefault(key, {}).setdefault(r["selector"], {})[int(r["seed"])] = (
            int(r["delivered_at_600"]), int(r["delivered_at_1200"]))
    out = []
    for (h, n), sels in sorted(by.items(), key=lambda kv: (list(label).index(kv[0][0])
                                                           if kv[0][0] in label else 999, kv[0][1])):
        if h not in label or learner not in sels or not all(f in sels for f in FIXED):
            continue
        name, values = label[h]
        seeds = sorted(set(sels[learner]).intersection(*(set(sels[f]) for f in FIXED)))
        if len(seeds) < 2:
            continue
        mean20 = {f: float(np.mean([sels[f][s][1] for s in seeds])) for f in FIXED}
        best = max(FIXED, key=lambda f: mean20[f])
        ei = np.array([sels[learner][s][1] for s in seeds], dtype=float)
        bf = np.array([sels[best][s][1] for s in seeds], dtype=float)
        rec = {"point": name, "values": values, "robots": n, "seeds": len(seeds), "best": best,
               "ei": float(ei.mean()), "best_mean": float(bf.mean()),
               "ei_10": float(np.mean([sels[learner][s][0] for s in seeds])),
               "best_10": float(np.mean([sels[best][s][0] for s in seeds])),
               "ceiling": bool(bf.mean() >= CEILING)}
        rec["r"] = rec["ei"] / rec["best_mean"] if rec["best_mean"] > 0 else float("nan")
        if ei.std() > 0 or bf.std() > 0:
            ci = stats.bootstrap((ei, bf), lambda a, b, axis: np.mean(a, axis=axis) / np.mean(b, axis=axis),
                                 paired=True, vectorized=True, n_resamples=9999, method="percentile",
                                 random_state=0).confidence_interval
            rec["r_low"], rec["r_high"] = float(ci.low), float(ci.high)
        else:
            rec["r_low"] = rec["r_high"] = rec["r"]
        p = tost(list(ei), list(bf), MARGIN * max(ei.mean(), bf.mean()))
        rec["tost_p"] = p
        rec["works"] = None if rec["ceiling"] else bool(p < ALPHA)
        out.append(rec)
    return out


def effects(recs: list[dict]) -> dict[int, list[tuple[str, float, float, float]]]:
    """Per size: (factor, coefficient of log R, 95 % interval low, high) from an OLS fit
    over the points that are not ceilings and have R > 0."""
    import numpy as np
    from scipy import stats

    out = {}
    for n in SIZES:
        use = [r for r in recs if r["robots"] == n and not r["ceiling"] and r["r"] > 0]
        k = len(FACTORS) + 1
        if len(use) <= k:
            continue
        X = np.array([[1.0] + [coded(f, r["values"][f]) for f, *_ in FACTORS] for r in use])
        y = np.log([r["r"] for r in use])
        beta, *_ = np.linalg.lstsq(X, y, rcond=None)
        resid = y - X @ beta
        dof = len(use) - k
        sigma2 = float(resid @ resid) / dof
        cov = sigma2 * np.linalg.pinv(X.T @ X)
        t = stats.t.ppf(0.975, dof)
        out[n] = [(f, float(beta[i + 1]), float(beta[i + 1] - t * math.sqrt(cov[i + 1, i + 1])),
                   float(beta[i + 1] + t * math.sqrt(cov[i + 1, i + 1]))) for i, (f, *_) in enumerate(FACTORS)]
    return out


def ranking(eff: dict[int, list]) -> list[tuple[str, float]]:
    if not eff:
        return []
    mean_abs = {f: sum(abs(c[1]) for n in eff for c in eff[n] if c[0] == f) / len(eff) for f, *_ in FACTORS}
    return sorted(mean_abs.items(), key=lambda kv: -kv[1])


def report(d: Path) -> tuple[str, list[dict], list[tuple[str, float]]]:
    from ei_sim.experiments.sweep import read_table

    table = read_table(d / "results.csv")
    rows = [dict(zip(table.header, r)) for r in table.rows]
    label = labels_of(spec_text(), design())
    recs = cells(rows, label)
    eff = effects(recs)
    rank = ranking(eff)
    # beside EI, the other two learners' R (reported, not part of the rules)
    other = {s: {(r["point"], r["robots"]): r for r in cells(rows, label, learner=s)} for s in ("aei", "rnd")}
    lines = ["# Where EI works: the map", "",
             f"From `{d / 'results.csv'}` ({len(rows)} trials) by `scripts/where_ei_works.py --report "
             f"{d}`, by the rules of docs/where_ei_works.md.  R = EI's deliveries at 20 minutes over the "
             "best fixed method's (95 % paired bootstrap interval); works = equivalent within 10 % by "
             "TOST at alpha 0.05; a ceiling (the best fixed method at 38 of 40 or more) counts neither "
             "way, with the 10-minute means beside.", "",
             "| point | robots | best fixed | EI | R [95 %] | TOST p | works | 10 min: EI / best | AEI R | RND R |",
             "| --- | ---: | --- | ---: | --- | ---: | --- | --- | ---: | ---: |"]
    for r in recs:
        works = "ceiling" if r["ceiling"] else ("yes" if r["works"] else "no")
        beside = [other[s].get((r["point"], r["robots"])) for s in ("aei", "rnd")]
        lines.append(f"| {r['point']} | {r['robots']} | {r['best']} {r['best_mean']:.1f} | {r['ei']:.1f} | "
                     f"{r['r']:.2f} [{r['r_low']:.2f}, {r['r_high']:.2f}] | {r['tost_p']:.3g} | {works} | "
                     f"{r['ei_10']:.1f} / {r['best_10']:.1f} | "
                     + " | ".join(f"{b['r']:.2f}" if b else "-" for b in beside) + " |")
    lines += ["", "## Each learner over the points", "",
              "The median R over the 48 points at each size, ceilings left out (EI by the rules; AEI and "
              "RND beside it, reported):", "",
              "| robots | " + " | ".join(("EI", "AEI", "RND")) + " |", "| ---: | ---: | ---: | ---: |"]
    import statistics
    for n in SIZES:
        meds = []
        for src in (recs, list(other["aei"].values()), list(other["rnd"].values())):
            rs = [r["r"] for r in src if r["robots"] == n and not r["ceiling"]]
            meds.append(f"{statistics.median(rs):.2f} ({len(rs)})" if rs else "-")
        lines.append(f"| {n} | " + " | ".join(meds) + " |")
    lines += ["", "## The factors, ranked (mean |coefficient| of log R over the sizes, OLS main effects)", "",
              "| rank | factor | mean abs | " + " | ".join(f"{n} robots: coef [95 %]" for n in eff) + " |",
              "| ---: | --- | ---: |" + " --- |" * len(eff)]
    for i, (f, m) in enumerate(rank, 1):
        cols = []
        for n in eff:
            c = next(x for x in eff[n] if x[0] == f)
            cols.append(f"{c[1]:+.3f} [{c[2]:+.3f}, {c[3]:+.3f}]")
        lines.append(f"| {i} | `{f}` | {m:.3f} | " + " | ".join(cols) + " |")
    region = sorted({r["point"] for r in recs} - {r["point"] for r in recs if r["works"] is not True})
    lines += ["", "## The region where EI works at every size", "",
              (", ".join(f"`{p}`" for p in region) if region else
               "None: at no point does EI work at 15, 25 and 39 robots alike (a ceiling counts as neither)."), ""]
    return "\n".join(lines), recs, rank


def picture(recs: list[dict], rank: list[tuple[str, float]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import numpy as np

    top = [f for f, _ in rank[:4]] or [f for f, *_ in FACTORS[:4]]
    fig, axes = plt.subplots(1, len(top), figsize=(4.2 * len(top), 3.6), sharey=True, squeeze=False)
    for ax, f in zip(axes[0], top):
        _f, default, low, high, kind = next(x for x in FACTORS if x[0] == f)
        for k, (n, color) in enumerate(zip(SIZES, ("tab:blue", "tab:orange", "tab:green"))):
            pts = [(coded(f, r["values"][f]), r["r"], r["ceiling"]) for r in recs if r["robots"] == n]
            if kind == "cat":  # two levels: each size a column of its own beside the level
                jitter = np.random.default_rng(k).uniform(-0.05, 0.05, len(pts))
                pts = [(x + (k - 1) * 0.22 + j, y, c) for (x, y, c), j in zip(pts, jitter)]
            ax.scatter([x for x, _, c in pts if not c], [y for _, y, c in pts if not c], s=14, color=color,
                       label=f"{n} robots")
            ax.scatter([x for x, _, c in pts if c], [y for _, y, c in pts if c], s=14, facecolors="none",
                       edgecolors=color)
        ax.axhline(0.9, color="0.5", linestyle="--", linewidth=0.8)
        ax.axvline(coded(f, default), color="0.8", linewidth=0.8, zorder=0)  # the default
        ax.set_title(f, fontsize=9)
        if kind == "cat":
            ax.set_xticks([-1, 1], [str(low), str(high)])
            ax.set_xlim(-1.6, 1.6)
            ax.set_xlabel("level (grey line: the default)")
        else:
            ax.set_xticks([-1, 0, 1], [f"{low:g}", "", f"{high:g}"])
            ax.set_xlabel("value (grey line: the default)")
    axes[0][0].set_ylabel("R = EI / best fixed method (20 min)")
    axes[0][-1].legend(fontsize=7, title="open: ceiling", title_fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


# -- item 3: the selector the project proposes, on fresh seeds ------------------------------

#: what the proposal changes, argued from the map (docs/where_ei_works.md, "The proposal");
#: fixed after the map's results were committed, before any of its own trials ran
PROPOSAL = {"robot.active_until": "clear"}
PROPOSAL_SIZES = (3, 5, 15, 25, 35, 39)  # Figure 2's group sizes
PROPOSAL_SEED_BASE = 100  # seeds 100-109: reserved by the design, never used by the map
PROPOSAL_LEARNERS = ("ei", "aei")
CENTRE = {"world.home_at": [0.5, 0.5]}


def proposal_points() -> list[tuple[str, dict]]:
    shipped = {"robot.active_until": "manoeuvre"}
    return [("default world, as shipped", dict(shipped)), ("default world, proposed", dict(PROPOSAL)),
            ("centre home, as shipped", {**shipped, **CENTRE}), ("centre home, proposed", {**PROPOSAL, **CENTRE})]


def proposal_spec_text() -> str:
    lines = ['# The selector docs/where_ei_works.md proposes, on the seeds the map never used, written',
             '# by scripts/where_ei_works.py --write-proposal-spec: do not edit by hand.',
             'name = "where-ei-works-proposal"',
             'description = "The proposal of docs/where_ei_works.md (EI and AEI with ' +
             ", ".join(f"{k} = {v}" for k, v in PROPOSAL.items()) +
             ') against the fixed methods, at every group size of Figure 2, seeds 100-109, default world and centre home"',
             f'robots = [{", ".join(str(n) for n in PROPOSAL_SIZES)}]',
             'selectors = ["noise", "aggression", "repel", "ei", "aei"]',
             'costs = ["none"]', 'trials = 10', f'seed_base = {PROPOSAL_SEED_BASE}', 'duration_s = 1200',
             'checkpoints_s = [600, 1200]', '']
    return "\n".join(lines + _variant_blocks(proposal_points()))


def proposal_report(d: Path) -> str:
    from ei_sim.experiments.sweep import read_table

    table = read_table(d / "results.csv")
    rows = [dict(zip(table.header, r)) for r in table.rows]
    label = labels_of(proposal_spec_text(), proposal_points())
    lines = ["# The proposal on fresh seeds", "",
             f"From `{d / 'results.csv'}` ({len(rows)} trials, seeds {PROPOSAL_SEED_BASE}-"
             f"{PROPOSAL_SEED_BASE + 9}) by `scripts/where_ei_works.py --proposal {d}`; the same rules "
             "as the map (R over the best fixed method at 20 minutes, paired bootstrap interval, TOST "
             "within 10 %, ceilings counted neither way).", "",
             "| world, rule | robots | best fixed | learner | mean | R [95 %] | TOST p | works | 10 min: learner / best |",
             "| --- | ---: | --- | --- | ---: | --- | ---: | --- | --- |"]
    recs = {s: cells(rows, label, learner=s) for s in PROPOSAL_LEARNERS}
    order = [p for p, _ in proposal_points()]
    for r in sorted((r | {"learner": s} for s, rs in recs.items() for r in rs),
                    key=lambda r: (order.index(r["point"]), r["robots"], PROPOSAL_LEARNERS.index(r["learner"]))):
        works = "ceiling" if r["ceiling"] else ("yes" if r["works"] else "no")
        lines.append(f"| {r['point']} | {r['robots']} | {r['best']} {r['best_mean']:.1f} | {r['learner']} | "
                     f"{r['ei']:.1f} | {r['r']:.2f} [{r['r_low']:.2f}, {r['r_high']:.2f}] | "
                     f"{r['tost_p']:.3g} | {works} | {r['ei_10']:.1f} / {r['best_10']:.1f} |")
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write-spec", type=Path, metavar="PATH", help="write the sweep spec here")
    ap.add_argument("--report", type=Path, metavar="DIR", help="the map of the sweep in DIR")
    ap.add_argument("--write-proposal-spec", type=Path, metavar="PATH",
                    help="write the proposal's sweep spec (item 3) here")
    ap.add_argument("--proposal", type=Path, metavar="DIR",
                    help="the proposal's table (DIR/proposal.md) from its sweep in DIR")
    args = ap.parse_args()
    if args.proposal is not None:
        if not (args.proposal / "results.csv").is_file():
            print(f"where_ei_works.py: no {args.proposal / 'results.csv'}", file=sys.stderr)
            return 2
        (args.proposal / "proposal.md").write_text(proposal_report(args.proposal))
        print(f"wrote {args.proposal / 'proposal.md'}")
        return 0
    if args.write_proposal_spec is not None:
        if args.write_proposal_spec.exists():
            print(f"where_ei_works.py: {args.write_proposal_spec} exists; not rewritten", file=sys.stderr)
            return 2
        args.write_proposal_spec.parent.mkdir(parents=True, exist_ok=True)
        args.write_proposal_spec.write_text(proposal_spec_text())
        print(f"wrote {args.write_proposal_spec}: {len(proposal_points())} variants")
        return 0
    if args.report is not None:
        if not (args.report / "results.csv").is_file():
            print(f"where_ei_works.py: no {args.report / 'results.csv'}", file=sys.stderr)
            return 2
        text, recs, rank = report(args.report)
        (args.report / "map.md").write_text(text)
        picture(recs, rank, args.report / "figures" / "map.png")
        print(f"wrote {args.report / 'map.md'} ({len(recs)} cells) and figures/map.png")
        return 0
    text = spec_text()
    if args.write_spec is None:
        sys.stdout.write(text)
        return 0
    if args.write_spec.exists():
        print(f"where_ei_works.py: {args.write_spec} exists; the design is committed, not rewritten",
              file=sys.stderr)
        return 2
    args.write_spec.parent.mkdir(parents=True, exist_ok=True)
    args.write_spec.write_text(text)
    print(f"wrote {args.write_spec}: {len(design())} points")
    return 0


if __name__ == "__main__":
    sys.exit(main())
