"""The analysis: statistics against scipy, the claims' verdicts, plots, report, partial tables.

Tables here are synthetic (rows built with the sweep's own row formatter from made-up
summaries), so the expected means, intervals and p-values are known exactly and no
trial has to run; ``test_sweep.py`` analyses a real run of the quick preset.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import replace
from pathlib import Path

import pytest
from scipy import stats

from ei_coordination.config import TrialConfig
from ei_sim.cli import main as cli
from ei_sim.experiments.analyze import analyze_dirs, describe, welch
from ei_sim.experiments.spec import config_hash
from ei_sim.world.summary import TrialSummary
from ei_sim.experiments.sweep import RESULTS, ResultsWriter, columns, make_row

BASE = TrialConfig(duration_s=1200.0, checkpoints_s=(600.0, 1200.0))
HASH = config_hash(BASE)


def summary(cfg: TrialConfig, seed: int, at600: int, at1200: int, **fields) -> TrialSummary:
    return TrialSummary(**{"seed": seed, "robots": cfg.robots, "selector": cfg.selector, "cost": cfg.cost.scenario,
            "duration_s": cfg.duration_s, "pucks_delivered": at1200,
            "delivered_at": {"600": at600, "1200": at1200}, "conflicts": 10 * cfg.robots,
            "fuel_spent": 1.5, "method_uses": {"noise": 1, "aggression": 2, "repel": 3},
            "dead_robots": 0, "events_digest": "0" * 64, **fields})


def write_table(d: Path, data: dict[tuple[str, str, int], list[tuple[int, int]]]) -> Path:
    """data: (cost, selector, robots) -> one (deliveries at 600 s, at 1200 s) per seed."""
    d.mkdir(parents=True, exist_ok=True)
    with ResultsWriter(d / RESULTS, columns(BASE), write_header=True) as w:
        for (cost, sel, robots), trials in data.items():
            cfg = replace(BASE, robots=robots, selector=sel, cost=replace(BASE.cost, scenario=cost))
            for seed, (a, b) in enumerate(trials):
                w.append(make_row(cfg, seed, HASH, summary(cfg, seed, a, b)))
    return d


# ten seeds a point: the fewest a claim's verdict takes (MIN_TRIALS)
EI_C = [(20, 30), (22, 33), (21, 31), (23, 34), (20, 32)] * 2
ACIM_C = [(15, 25), (17, 26), (16, 27), (14, 24), (18, 28)] * 2


def test_mean_and_ci_match_scipy():
    xs = [30.0, 33.0, 31.0, 34.0, 32.0]
    st = describe(xs)
    lo, hi = stats.t.interval(0.95, len(xs) - 1, loc=st.mean, scale=stats.sem(xs))
    assert st.mean == pytest.approx(32.0) and st.n == 5
    assert st.mean - st.half == pytest.approx(lo) and st.mean + st.half == pytest.approx(hi)
    assert math.isnan(describe([3.0]).half)


def test_welch_matches_scipy_and_handles_zero_variance():
    a, b = [30.0, 33, 31, 34, 32], [25.0, 26, 27, 24, 28]
    ref = stats.ttest_ind(a, b, equal_var=False, alternative="greater").pvalue
    assert welch(a, b, "greater") == pytest.approx(ref)
    assert welch(b, a, "less") == pytest.approx(ref)
    assert welch([40.0] * 3, [38.0] * 3, "greater") == 0.0  # saturated at the pucks: certain
    assert welch([40.0] * 3, [40.0] * 3, "greater") == 1.0
    assert math.isnan(welch([1.0], [2.0, 3.0], "greater"))


def test_unknown_costs_claim_and_report(tmp_path: Path):
    d = write_table(tmp_path / "fig2c", {("unknown", "ei", 3): EI_C, ("unknown", "acim", 3): ACIM_C,
                                         ("unknown", "ei", 5): EI_C, ("unknown", "acim", 5): EI_C})
    res = analyze_dirs([d], d, command="ei-forage analyze fig2c")
    c1 = {(t.checkpoint, t.robots): t for t in res.tests if t.claim.cid == "c1"}
    a = [float(x[1]) for x in EI_C]
    b = [float(x[1]) for x in ACIM_C]
    p = stats.ttest_ind(a, b, equal_var=False, alternative="greater").pvalue
    assert c1[("1200", "3")].p == pytest.approx(p) and c1[("1200", "3")].verdict == "holds"
    assert c1[("1200", "5")].verdict == "does not hold"  # identical samples
    pooled = c1[("1200", "all")]
    assert pooled.a_stat.n == 20 and pooled.p == pytest.approx(
        stats.ttest_ind(a + a, b + a, equal_var=False, alternative="greater").pvalue)
    text = res.report.read_text()
    assert "ei-forage analyze fig2c" in text and "p = 0.0027" in text
    assert (f"{p:.2g}" if p < 0.001 else f"{p:.4f}") in text
    assert "![Figure 2(c)](figures/fig2c_unknown.png)" in text
    png = d / "figures" / "fig2c_unknown.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with open(res.points, newline="") as f:
        pts = list(csv.DictReader(f))
    row = next(r for r in pts if r["selector"] == "ei" and r["robots"] == "3" and r["checkpoint_s"] == "1200")
    assert row["n"] == "10" and float(row["mean"]) == pytest.approx(32.0)


def test_no_cost_and_known_cost_claims(tmp_path: Path):
    good, bad = [(30, 34), (31, 35), (29, 33), (30, 34)] * 3, [(10, 15), (12, 14), (11, 16), (9, 13)] * 3
    d = write_table(tmp_path / "ab", {
        ("none", "ei", 3): good, ("none", "acim", 3): good, ("none", "repel", 3): bad,
        ("known", "ei", 3): good, ("known", "ei-nofuel", 3): good, ("known", "acim", 3): good,
        ("known", "acim-nofuel", 3): bad})
    res = analyze_dirs([d], d, command="x", plots=False)
    v = {(t.claim.cid, t.checkpoint): t for t in res.tests}
    assert v[("a1", "1200")].b == "acim" and v[("a1", "1200")].verdict == "holds"
    for cid in ("b1", "b2", "b3", "b4", "b5"):
        assert v[(cid, "1200")].verdict == "holds", cid
    assert not (d / "figures").exists()


def test_a_worse_ei_fails_the_not_worse_claim(tmp_path: Path):
    d = write_table(tmp_path / "a", {("none", "ei", 3): [(10, 15), (12, 14), (11, 16), (9, 13)] * 3,
                                     ("none", "repel", 3): [(30, 34), (31, 35), (29, 33), (30, 34)] * 3})
    res = analyze_dirs([d], d, command="x", plots=False)
    t = next(t for t in res.tests if t.claim.cid == "a1" and t.checkpoint == "1200")
    assert t.b == "repel" and t.p < 0.05 and t.verdict == "does not hold"


def test_partial_table_with_a_torn_row(tmp_path: Path):
    d = write_table(tmp_path / "p", {("unknown", "ei", 3): EI_C, ("unknown", "acim", 3): ACIM_C[:1]})
    (d / "sweep.json").write_text(json.dumps({"name": "fig2c", "planned_trials": 360,
                                              "runs": [{"command": "ei-forage sweep fig2c --out p"}]}))
    with open(d / RESULTS, "a") as f:
        f.write("3,acim,1200.0,")
    assert cli.main(["analyze", str(d)]) == 0
    text = (d / "report.md").read_text()
    assert "partial: 11 of 360 planned trials" in text and "partial last row" in text
    assert "ei-forage sweep fig2c --out p" in text
    c1 = [line for line in text.splitlines() if line.startswith("| c1 | 20 min | 3 |")]
    assert c1 and "not tested: 10 and 1 trials" in c1[0]  # no test yet, but no crash either


def test_several_dirs_merge_into_one_report(tmp_path: Path):
    a = write_table(tmp_path / "a", {("none", "ei", 3): EI_C, ("none", "acim", 3): ACIM_C})
    c = write_table(tmp_path / "c", {("unknown", "ei", 3): EI_C, ("unknown", "acim", 3): ACIM_C})
    out = tmp_path / "fig2"
    assert cli.main(["analyze", str(a), str(c), str(a), "--out", str(out), "--no-plots"]) == 0
    text = (out / "report.md").read_text()
    assert "## (a) no costs" in text and "## (c) unknown" in text
    assert "40 trials" in text  # the directory given twice counts once


def test_bad_input_exits_2(tmp_path: Path, capsys):
    assert cli.main(["analyze", str(tmp_path / "missing")]) == 2
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / RESULTS).write_text("")
    assert cli.main(["analyze", str(tmp_path / "empty")]) == 2
    assert cli.main(["analyze", str(tmp_path / "a"), str(tmp_path / "b")]) == 2  # needs --out
    d = write_table(tmp_path / "ok", {("none", "ei", 3): EI_C})
    assert cli.main(["analyze", str(d), "--alpha", "2"]) == 2
    errs = capsys.readouterr().err.strip().splitlines()
    assert len(errs) == 4 and all(e.startswith("ei-forage: error: ") for e in errs)


def test_tables_with_other_checkpoints_merge(tmp_path: Path):
    a = write_table(tmp_path / "a", {("unknown", "ei", 3): EI_C, ("unknown", "acim", 3): ACIM_C})
    # a second table whose trials only have a 600 s checkpoint column
    b = tmp_path / "b"
    b.mkdir()
    base = replace(BASE, duration_s=600.0, checkpoints_s=(600.0,))
    with ResultsWriter(b / RESULTS, columns(base), write_header=True) as w:
        cfg = replace(base, robots=5, selector="ei", cost=replace(base.cost, scenario="unknown"))
        s = summary(cfg, 0, 20, 20, delivered_at={"600": 20})
        w.append(make_row(cfg, 0, config_hash(base), s))
    res = analyze_dirs([a, b], tmp_path / "out", command="x")
    text = res.report.read_text()
    assert "| EI | 21.2 ± 0.9 (10) | 20.0 ± - (1) |" in text  # 10 min: both tables
    assert "| EI | 32.0 ± 1.1 (10) |  |" in text  # 20 min: only the first has it
    assert (tmp_path / "out" / "figures" / "fig2c_unknown.png").exists()


def test_a_ceiling_cell_is_marked_and_counted_neither_way(tmp_path: Path):
    """Where the best fixed method delivers 38 or more of the 40 pucks nothing can be told
    apart: the claim there gets no test (its verdict says why), the points, the report's
    table and the claim's count say so.  Below the ceiling (600 s here) the same data is
    tested as usual."""
    worse = [(10, 15), (12, 14), (11, 16), (9, 13)] * 3
    top = [(30, 38), (31, 39), (29, 37), (30, 38)] * 3  # 38.0 at 1200 s: the ceiling
    d = write_table(tmp_path / "c", {("none", "ei", 3): worse, ("none", "repel", 3): top})
    res = analyze_dirs([d], d, command="x", plots=True)
    t = {t.checkpoint: t for t in res.tests if t.claim.cid == "a1"}
    assert t["1200"].verdict.startswith("ceiling: Repel delivers 38.0") and math.isnan(t["1200"].p)
    assert t["1200"].equivalence == "ceiling"
    assert t["600"].verdict == "does not hold"  # 30 of 40 at 600 s: no ceiling there
    with open(res.points, newline="") as f:
        marks = {(r["selector"], r["checkpoint_s"]): r["ceiling"] for r in csv.DictReader(f)}
    assert marks == {("ei", "600"): "0", ("ei", "1200"): "1", ("repel", "600"): "0", ("repel", "1200"): "1"}
    text = res.report.read_text()
    assert "| selector | 3 robots (**ceiling**) |" in text and "| selector | 3 robots |" in text
    assert "holds at 0 of 2 (group size, checkpoint) pairs" in text and "1 at the ceiling, counted neither way" in text


def test_a_panel_without_fixed_methods_takes_its_best_selector_for_the_ceiling(tmp_path: Path):
    """Panels (b) and (c) run no fixed method: a cell where the best selector there
    delivers 38 or more is the ceiling; the claim b4 there is counted neither way."""
    top = [(30, 39), (31, 39), (29, 38), (30, 40)] * 3
    low = [(10, 15), (12, 14), (11, 16), (9, 13)] * 3
    d = write_table(tmp_path / "k", {("known", "ei", 3): low, ("known", "acim", 3): top})
    res = analyze_dirs([d], d, command="x", plots=False)
    b4 = {t.checkpoint: t for t in res.tests if t.claim.cid == "b4"}
    assert b4["1200"].verdict.startswith("ceiling: ACIM delivers 39.0")
    assert b4["600"].verdict == "does not hold"
