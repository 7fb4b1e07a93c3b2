"""The design of docs/where_ei_works.md (scripts/where_ei_works.py) and the spec's
``[[variants]]`` blocks that carry it."""

from __future__ import annotations

from pathlib import Path

import pytest

from ei_sim.experiments.spec import SpecError, load_spec
from support.helpers import load_script

ROOT = Path(__file__).resolve().parents[1]
wew = load_script("where_ei_works")


def test_the_design_is_the_documented_one():
    points = wew.design()
    assert len(points) == 48
    default = dict(points[0][1])
    assert points[0][0] == "default"
    oat = [v for label, v in points[1:24]]
    assert len(oat) == 23
    for values in oat:  # one factor at a time: each differs from the default in one field
        assert sum(values[k] != default[k] for k in default) == 1
    lhs = [v for label, v in points[24:]]
    assert len(lhs) == 24 and all(label.startswith("lhs") for label, _ in points[24:])
    for f, d, low, high, kind in wew.FACTORS:
        levels = [v[f] for v in lhs]
        if kind == "cat":
            assert set(map(str, levels)) == {str(low), str(high)}, f  # both levels sampled
        else:
            assert all(low <= x <= high for x in levels), f
            assert len(set(levels)) == 24, f  # a Latin hypercube: every stratum once


def test_the_committed_spec_is_the_script_s_and_loads():
    path = ROOT / "docs" / "results" / "where_ei_works" / "spec.toml"
    assert path.read_text() == wew.spec_text()
    spec = load_spec(str(path))
    assert len(spec.variants) == 48 and len(spec.seeds) == 10 and len(spec.points) == 18
    # and the shipped preset (`ei-forage sweep where-ei-works`) is the same design
    preset = ROOT / "src" / "ei_sim" / "ei_sim" / "presets" / "where-ei-works.toml"
    assert preset.read_text() == wew.spec_text()
    assert [v.config_hash for v in load_spec("where-ei-works").variants] == [v.config_hash for v in spec.variants]


BASE = 'name = "t"\nrobots = [3]\nselectors = ["ei"]\ncosts = ["none"]\ntrials = 1\n'


@pytest.mark.parametrize("blocks, refusal", [
    ('[vary]\n"learning.rho" = [0.5]\n[[variants]]\n"learning.beta" = 0.2\n', "cannot both"),
    ('[[variants]]\n"rho" = 0.2\n', "SECTION.FIELD"),
    ('[[variants]]\n"learning.beta" = 0.2\n[[variants]]\n"learning.beta" = 0.2\n', "same variant twice"),
])
def test_bad_variants_blocks_are_refused(tmp_path, blocks, refusal):
    path = tmp_path / "spec.toml"
    path.write_text(BASE + blocks)
    with pytest.raises(SpecError, match=refusal):
        load_spec(str(path))


def test_variants_blocks_are_each_a_base_config(tmp_path):
    ok = tmp_path / "ok.toml"
    ok.write_text(BASE + '[[variants]]\n"learning.beta" = 0.2\n[[variants]]\n"robot.event_end" = "resolved"\n')
    spec = load_spec(str(ok))
    assert [v.base.learning.beta for v in spec.variants] == [0.2, 0.1]
    assert [v.base.robot.event_end for v in spec.variants] == ["timeout", "resolved"]


def _rows(ei_of):
    """Synthetic rows of the map's sweep: every point, size, fixed method and EI, 4 seeds;
    Repel the best fixed method (20 + seed pucks), EI ``ei_of(values, robots, seed)``."""
    from ei_sim.experiments.spec import parse_spec

    spec = parse_spec(wew.spec_text(), source="t")
    rows = []
    for (name, values), v in zip(wew.design(), spec.variants):
        for n in wew.SIZES:
            for seed in range(4):
                best = 39 if (name == "default" and n == 39) else 20 + seed
                for sel, d in (("noise", 5), ("aggression", 6), ("repel", best), ("ei", ei_of(values, n, seed))):
                    rows.append({"config_hash": v.config_hash, "robots": str(n), "seed": str(seed),
                                 "selector": sel, "delivered_at_600": str(d // 2), "delivered_at_1200": str(d)})
    return rows


def test_the_map_ranks_the_factor_that_decides_and_marks_ceilings():
    # EI's deliveries follow learning.beta alone: 60 % of Repel's at its low end, 100 % at its high
    def ei_of(values, n, seed):
        return round((20 + seed) * (0.8 + 0.2 * wew.coded("learning.beta", values["learning.beta"])))

    recs = wew.cells(_rows(ei_of))
    assert len(recs) == 48 * 3
    ceiling = [r for r in recs if r["ceiling"]]
    assert [(r["point"], r["robots"]) for r in ceiling] == [("default", 39)] and ceiling[0]["works"] is None
    rank = wew.ranking(wew.effects(recs))
    assert rank[0][0] == "learning.beta" and rank[0][1] > 5 * rank[1][1]
    high = [r for r in recs if r["point"] == "learning.beta=high"]  # R = 1: equivalent within 10 %
    assert all(r["works"] and r["r"] == 1.0 for r in high)
    low = [r for r in recs if r["point"] == "learning.beta=low"]
    assert all(not r["works"] and r["r_high"] < 0.9 for r in low)


def test_the_report_writes_the_map(tmp_path):
    import csv

    rows = _rows(lambda values, n, seed: 20 + seed)  # EI as good as Repel everywhere
    with (tmp_path / "results.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    text, recs, rank = wew.report(tmp_path)
    assert "| default | 39 | repel 39.0 |" in text and "ceiling" in text
    region = text.split("## The region where EI works at every size")[1]
    assert "`lhs00`" in region and "`default`" not in region  # the default is a ceiling at 39
    wew.picture(recs, rank, tmp_path / "map.png")
    assert (tmp_path / "map.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("flag", ["--report", "--proposal"])
def test_a_report_of_no_sweep_is_one_line_and_exit_2(tmp_path, flag):
    import subprocess
    import sys

    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "where_ei_works.py"), flag, str(tmp_path)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and "results.csv" in out.stderr


def test_the_proposal_runs_on_seeds_the_map_never_used(tmp_path):
    """Item 3: the proposal's spec (seeds 100-109, every group size of Figure 2, the
    default world and the centre home, each as shipped and as proposed) and its table on
    synthetic rows: EI as proposed as good as Repel, as shipped at 60 %."""
    import csv

    from ei_sim.experiments.spec import parse_spec

    spec = parse_spec(wew.proposal_spec_text(), source="t")
    map_seeds = set(parse_spec(wew.spec_text(), source="t").seeds)
    assert set(spec.seeds) == set(range(100, 110)) and not set(spec.seeds) & map_seeds
    assert sorted({p.robots for p in spec.points}) == [3, 5, 15, 25, 35, 39]
    homes = [v.base.world.home_at for v in spec.variants]
    assert [tuple(h[0]) if h and isinstance(h[0], (list, tuple)) else tuple(h) for h in homes] == \
        [(0.12, 0.12), (0.12, 0.12), (0.5, 0.5), (0.5, 0.5)]
    for (name, values), v in zip(wew.proposal_points(), spec.variants):
        assert ("proposed" in name) == all(v.values.get(k) == x for k, x in wew.PROPOSAL.items())
    rows = []
    for (name, values), v in zip(wew.proposal_points(), spec.variants):
        for n in (3, 39):
            for seed in range(100, 104):
                best = 20 + seed % 5
                ei = best if "proposed" in name else round(0.6 * best)
                for sel, d in (("noise", 5), ("aggression", 6), ("repel", best), ("ei", ei), ("aei", ei)):
                    rows.append({"config_hash": v.config_hash, "robots": str(n), "seed": str(seed),
                                 "selector": sel, "delivered_at_600": str(d // 2),
                                 "delivered_at_1200": str(d)})
    with (tmp_path / "results.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    text = wew.proposal_report(tmp_path)
    assert "| default world, proposed | 39 | repel 21.5 | ei | 21.5 | 1.00 [1.00, 1.00] |" in text
    assert "| centre home, as shipped | 3 | repel 21.5 | aei | 13.0 | 0.60" in text
    assert text.count("| yes |") == 8 and text.count("| no |") == 8


def test_the_committed_specs_are_not_rewritten(tmp_path):
    """--write-spec and --write-proposal-spec refuse an existing file: one line, exit 2
    (the design is committed before its runs; a rewrite would hide a change)."""
    import subprocess
    import sys

    for flag in ("--write-spec", "--write-proposal-spec"):
        target = tmp_path / "spec.toml"
        target.write_text("the committed one")
        out = subprocess.run([sys.executable, str(ROOT / "scripts" / "where_ei_works.py"), flag, str(target)],
                             capture_output=True, text=True, timeout=60)
        assert out.returncode == 2 and out.stderr.count("\n") == 1 and "not rewritten" in out.stderr, flag
        assert target.read_text() == "the committed one"
