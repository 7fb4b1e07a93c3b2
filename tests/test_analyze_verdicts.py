"""Statistics that do not overclaim (issue 24, item 2): no verdict from fewer than 10
trials a point or from constant samples; an equivalence test (TOST) with its margin
beside each "as good as" claim; the sweep's own warning and the config hashes explained
in report.md; intervals of deliveries never below zero."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from scipy import stats

from ei_sim.experiments.analyze import EQUIVALENCE_MARGIN, MIN_TRIALS, analyze_dirs, tost, welch

from test_analyze import write_table


def _tests(d: Path):
    res = analyze_dirs([d], d, command="x", plots=False)
    return res, {(t.claim.cid, t.checkpoint, t.robots): t for t in res.tests}


def test_two_seeds_of_constant_samples_give_no_verdict(tmp_path):
    # the `quick` preset's shape: 2 seeds, every trial delivering the same
    d = write_table(tmp_path / "q", {("unknown", "ei", 3): [(40, 40)] * 2,
                                     ("unknown", "acim", 3): [(38, 38)] * 2})
    (d / "sweep.json").write_text(json.dumps({
        "name": "quick", "planned_trials": 4,
        "description": "Quick look: the three panels of Figure 2 in miniature (not for conclusions)"}))
    res, t = _tests(d)
    c1 = t[("c1", "1200", "3")]
    assert c1.verdict.startswith("not tested: 2 and 2 trials") and "holds" not in c1.verdict
    text = res.report.read_text()
    assert "(not for conclusions)" in text
    assert f"only 2 trials; a claim gets a verdict only from at least {MIN_TRIALS}" in text
    assert "holds at 0 of" in text and "not tested" in text


def test_ten_constant_trials_are_degenerate(tmp_path):
    d = write_table(tmp_path / "c", {("unknown", "ei", 3): [(40, 40)] * 10,
                                     ("unknown", "acim", 3): [(38, 38)] * 10})
    _, t = _tests(d)
    assert t[("c1", "1200", "3")].verdict.startswith("not tested: both samples are constant")


def test_an_as_good_as_claim_gets_an_equivalence_test_with_its_margin(tmp_path):
    close = [(30, 34), (31, 35), (29, 33), (30, 34), (31, 34)] * 2  # below the ceiling of 38
    same = [(30, 34), (30, 35), (29, 34), (31, 33), (30, 34)] * 2
    d = write_table(tmp_path / "e", {("none", "ei", 3): close, ("none", "repel", 3): same})
    res, t = _tests(d)
    a1 = t[("a1", "1200", "3")]
    a = [float(x[1]) for x in close]
    b = [float(x[1]) for x in same]
    margin = EQUIVALENCE_MARGIN * max(sum(a) / 10, sum(b) / 10)
    assert a1.margin == margin and a1.verdict == "holds"
    # the two one-sided tests, by scipy directly
    lower = stats.ttest_ind([x + margin for x in a], b, equal_var=False, alternative="greater").pvalue
    upper = stats.ttest_ind([x - margin for x in a], b, equal_var=False, alternative="less").pvalue
    assert abs(a1.tost_p - max(lower, upper)) < 1e-12 and a1.equivalence == "equivalent"
    text = res.report.read_text()
    assert f"equivalent (p = " in text and f"±{margin:.2f})" in text
    assert "TOST" in text and "10% of the better" in text


def test_a_noisy_small_difference_is_not_shown_equivalent():
    a = [10.0, 30, 20, 40, 5, 35, 15, 25, 30, 10]
    b = [20.0, 25, 30, 22, 28, 26, 24, 21, 27, 29]
    assert welch(a, b, "less") > 0.05  # "not significantly worse" ...
    assert tost(a, b, 0.1 * 25.0) > 0.05  # ... but not equivalent either


def test_config_hashes_are_explained(tmp_path):
    d = write_table(tmp_path / "h", {("none", "ei", 3): [(30, 38)] * 10})
    res = analyze_dirs([d], d, command="x", plots=False)
    text = res.report.read_text()
    assert "A config hash covers every setting of a trial but its group size" in text
    assert "thresholds table" in text


def test_intervals_of_deliveries_stay_non_negative(tmp_path):
    rare = [(0, 0)] * 8 + [(0, 3), (0, 1)]
    d = write_table(tmp_path / "n", {("none", "ei", 39): rare})
    res = analyze_dirs([d], d, command="x", plots=False)
    with open(res.points, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["checkpoint_s"] == "1200"]
    assert rows and all(float(r["ci95_low"]) >= 0 for r in rows), rows
