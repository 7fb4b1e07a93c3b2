"""ACIM: CCC arithmetic, threshold lookup, the selector, thresholds files, acim-train."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from ei_coordination.selectors.acim import (AcimSelector, Thresholds, decision_costs, load_thresholds,
                                  parse_thresholds, timeline_cost, windowed_cost)
from ei_coordination.config import AcimConfig, ConfigError
from ei_coordination.ei import Timeline
from ei_msgs_py.records import Method
from ei_sim.experiments.acim_train import best_method, learn_thresholds
from ei_sim.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
DT = 0.1
N, A, R = Method.NOISE, Method.AGGRESSION, Method.REPEL


def timeline_with_two_events(fuel_weight: float = 0.0) -> Timeline:
    """Event 0 active over ticks [100, 200) burning 10 fuel; event 1 starts at 350."""
    tl = Timeline(0, DT, fuel_weight)
    tl.start(100, method=N, other=1, fuel=100.0)
    tl.end_active(200, fuel=90.0)
    tl.start(350, method=R, other=2, fuel=89.0)  # closes event 0; event 1 is open and active
    return tl


def table(bounds, methods, other=None) -> dict:
    t = {"bounds": bounds, "methods": methods}
    return {"fuel_aware": t, "fuel_unaware": other or t}


def write(tmp_path: Path, doc, name: str = "t.json") -> str:
    p = tmp_path / name
    p.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return str(p)


# ------------------------------------------------------------------------ CCC


class TestCcc:
    def test_full_window_counts_closed_and_current_event_up_to_now(self):
        tl = timeline_with_two_events()
        # window [100, 400): event 0 all 10 s, the open event 350..400 = 5 s
        assert timeline_cost(tl, 400, 30.0, 0.0) == pytest.approx(15 / 30)

    def test_event_begun_before_window_is_clipped(self):
        tl = timeline_with_two_events()
        # window [150, 450): event 0 only [150, 200) = 5 s; the open event 10 s
        assert timeline_cost(tl, 450, 30.0, 0.0) == pytest.approx(15 / 30)
        # window [250, 550): event 0 left the window entirely; open event 20 s
        assert timeline_cost(tl, 550, 30.0, 0.0) == pytest.approx(20 / 30)

    def test_fuel_of_a_clipped_event_counts_pro_rata(self):
        tl = timeline_with_two_events()
        # event 0: half inside the window -> 5 of its 10 fuel; the open event: 89 - 87
        got = timeline_cost(tl, 450, 30.0, 0.1, fuel_now=87.0)
        assert got == pytest.approx((15 + 0.1 * (5 + 2)) / 30)

    def test_current_event_in_passive_interval_counts_to_its_active_end(self):
        tl = timeline_with_two_events()
        tl.end_active(380, fuel=85.0)  # event 1: 3 s active, 4 fuel
        assert timeline_cost(tl, 450, 30.0, 0.0) == pytest.approx((5 + 3) / 30)
        assert timeline_cost(tl, 450, 30.0, 0.5) == pytest.approx((8 + 0.5 * (5 + 4)) / 30)

    def test_window_cannot_reach_before_the_trial(self):
        tl = Timeline(0, DT, 0.0)
        tl.start(50, method=N, other=1, fuel=0.0)
        tl.end_active(100, fuel=0.0)
        tl.start(150, method=N, other=1, fuel=0.0)
        # 15 s elapsed of a 30 s window: the rate is over the 15 s that exist
        assert timeline_cost(tl, 150, 30.0, 0.0) == pytest.approx(5 / 15)
        assert windowed_cost([], 0, DT, 30.0, 0.0) == 0.0

    def test_fuel_term_only_in_the_fuel_aware_variant(self):
        cfg = AcimConfig(window_s=30.0, fuel_weight=0.5)
        tbl = parse_thresholds(table([], ["noise"]))
        tl = timeline_with_two_events()
        aware = AcimSelector("acim", tbl, cfg, DT)
        unaware = AcimSelector("acim-nofuel", tbl, cfg, DT)
        # at the open event's first tick (as the controller asks): event 0's 10 s, 10 fuel
        tl2 = Timeline(0, DT, 0.0)
        tl2.start(100, method=N, other=1, fuel=100.0)
        tl2.end_active(200, fuel=90.0)
        tl2.start(350, method=N, other=2, fuel=89.0)
        assert unaware.ccc(350, tl2) == pytest.approx(10 / 30)
        assert aware.ccc(350, tl2) == pytest.approx((10 + 0.5 * 10) / 30)
        assert aware.ccc(400, tl) > unaware.ccc(400, tl)

    def test_decision_costs_replays_what_the_selector_saw(self):
        """Offline training measures the CCC exactly as the selector does at run time."""
        tbl = parse_thresholds(table([], ["noise"]))
        sel = AcimSelector("acim", tbl, AcimConfig(window_s=5.0, fuel_weight=0.2), DT)
        tl = Timeline(3, DT, 0.0)
        seen = []
        fuel = 100.0
        starts = [3, 20, 31, 60, 70, 75, 140, 150]
        for k, s in enumerate(starts):
            tl.start(s, method=N, other=0, fuel=fuel)
            seen.append(sel.ccc(s, tl))
            fuel -= 0.7 * (k + 1)
            tl.end_active(s + 2 + k % 3, fuel=fuel)
        tl.finish(200, fuel)
        assert decision_costs(tl.closed, DT, 5.0, 0.2) == pytest.approx(seen)


# ----------------------------------------------------------------- thresholds


class TestThresholds:
    def test_lookup_boundaries_belong_to_the_band_above(self):
        t = Thresholds((0.2, 0.5), (N, A, R))
        assert [t.lookup(x) for x in (0.0, 0.1999, 0.2, 0.3, 0.5, 7.0)] == [N, N, A, A, R, R]

    def test_single_band(self):
        assert Thresholds((), (A,)).lookup(123.0) == A

    @pytest.mark.parametrize("bounds,methods", [((0.5, 0.2), (N, A, R)), ((0.2, 0.2), (N, A, R)),
                                                ((0.2,), (N,))])
    def test_invalid_tables(self, bounds, methods):
        with pytest.raises(ValueError):
            Thresholds(bounds, methods)

    def test_selector_switches_when_its_ccc_crosses_a_threshold(self):
        tbl = parse_thresholds(table([0.3], ["noise", "repel"]))
        sel = AcimSelector("acim-nofuel", tbl, AcimConfig(window_s=30.0), DT)
        tl = Timeline(0, DT, 0.0)
        tl.start(100, method=N, other=1, fuel=0.0)
        assert sel.choose(lambda: 0.5, 100, tl) == N  # nothing spent yet
        tl.end_active(150, fuel=0.0)  # 5 s of 30
        tl.start(200, method=N, other=1, fuel=0.0)
        assert sel.choose(lambda: 0.5, 200, tl) == N
        assert sel.last_ccc == pytest.approx(5 / 20)
        tl.end_active(280, fuel=0.0)  # 8 s more: 13 s of the last 30
        tl.start(300, method=N, other=1, fuel=0.0)
        assert sel.choose(lambda: 0.5, 300, tl) == R
        assert sel.last_ccc == pytest.approx(13 / 30)
        tl.end_active(301, fuel=0.0)  # a long quiet spell: back below the bound
        tl.start(800, method=N, other=1, fuel=0.0)
        assert sel.choose(lambda: 0.5, 800, tl) == N

    def test_variants_pick_their_own_table(self):
        tbl = parse_thresholds(table([], ["noise"], {"bounds": [], "methods": ["repel"]}))
        tl = Timeline(0, DT, 0.0)
        tl.start(10, method=N, other=1, fuel=0.0)
        assert AcimSelector("acim", tbl, AcimConfig(), DT).choose(lambda: 0.0, 10, tl) == N
        assert AcimSelector("acim-nofuel", tbl, AcimConfig(), DT).choose(lambda: 0.0, 10, tl) == R


class TestLoadThresholds:
    def test_round_trip(self, tmp_path):
        t = load_thresholds(write(tmp_path, table([0.1, 0.4], ["noise", "aggression", "repel"])))
        assert t.fuel_aware == Thresholds((0.1, 0.4), (N, A, R))

    @pytest.mark.parametrize("doc,fragment", [
        ("{not json", "malformed"),
        ("", "malformed"),
        ([], "JSON object"),
        ({"fuel_aware": {"bounds": [], "methods": ["noise"]}}, "fuel_unaware"),
        (table([0.1], ["noise"]), "one more method"),
        (table([0.4, 0.1], ["noise", "aggression", "repel"]), "strictly increasing"),
        (table([0.1, 0.1], ["noise", "aggression", "repel"]), "strictly increasing"),
        (table([0.1], ["noise", "teleport"]), "teleport"),
        (table(["0.1"], ["noise", "repel"]), "finite numbers"),
        (table([float("nan")], ["noise", "repel"]), "finite numbers"),
        (table(0.1, ["noise"]), "lists"),
        ({**table([], ["noise"]), "format": "other/9"}, "format"),
        ({"fuel_aware": {"bounds": [], "methods": ["noise"], "x": 1},
          "fuel_unaware": {"bounds": [], "methods": ["noise"]}}, "unknown key"),
    ])
    def test_bad_files_are_one_line_config_errors(self, tmp_path, doc, fragment):
        with pytest.raises(ConfigError) as e:
            load_thresholds(write(tmp_path, doc))
        assert fragment in str(e.value) and "\n" not in str(e.value)

    def test_missing_file(self, tmp_path):
        with pytest.raises(ConfigError, match="cannot read") as e:
            load_thresholds(str(tmp_path / "nope.json"))
        assert "\n" not in str(e.value)

    def test_shipped_file_loads_and_is_documented(self):
        t = load_thresholds("")
        assert t.fuel_aware.methods and t.fuel_unaware.methods
        prov = t.provenance
        assert prov["command"].startswith("ei-forage acim-train")
        for key in ("sizes", "seeds", "duration_s", "package_version", "variants"):
            assert key in prov
        doc = (ROOT / "docs" / "acim.md").read_text()
        assert prov["command"] in doc, "docs/acim.md must quote the command that made the file"
        shipped = ROOT / "src/ei_coordination/ei_coordination/data/acim_thresholds.json"
        assert load_thresholds(str(shipped)) == t.__class__(t.fuel_aware, t.fuel_unaware,
                                                             t.provenance, str(shipped))


# ---------------------------------------------------------------- the rule


def stats(deliveries: float, ccc: float, time_avg: float = 0.0) -> dict[str, float]:
    return {"deliveries_mean": deliveries, "ccc_mean": ccc, "delivered_time_avg_mean": time_avg}


class TestRule:
    def test_best_method_and_ties(self):
        assert best_method({N: stats(5, 0), A: stats(7, 0), R: stats(6, 0)}) == A
        assert best_method({N: stats(7, 0, 1.0), A: stats(7, 0, 2.0), R: stats(6, 0)}) == A
        assert best_method({N: stats(7, 0, 2.0), A: stats(7, 0, 2.0), R: stats(7, 0, 2.0)}) == N

    def test_bound_at_midpoint_of_operating_points(self):
        per_size = {3: {N: stats(10, 0.1), A: stats(8, 0.3), R: stats(9, 0.2)},
                    15: {N: stats(5, 0.4), A: stats(6, 0.6), R: stats(9, 0.5)},
                    39: {N: stats(1, 0.7), A: stats(2, 0.9), R: stats(3, 0.8)}}
        t, bests, skipped = learn_thresholds(per_size)
        assert t == Thresholds((0.3,), (N, R))  # (0.1 + 0.5) / 2; repel stays best at 39
        assert [b["method"] for b in bests] == ["noise", "repel", "repel"]
        assert skipped == []

    def test_change_without_rising_ccc_is_skipped(self):
        per_size = {3: {N: stats(10, 0.5), A: stats(8, 0.3), R: stats(9, 0.2)},
                    15: {N: stats(5, 0.4), A: stats(6, 0.6), R: stats(9, 0.45)}}
        t, _, skipped = learn_thresholds(per_size)
        assert t == Thresholds((), (N,))
        assert skipped and skipped[0]["between"] == [3, 15]

    def test_three_bands(self):
        per_size = {3: {N: stats(9, 0.1), A: stats(1, 0.1), R: stats(1, 0.1)},
                    15: {N: stats(1, 0.3), A: stats(9, 0.3), R: stats(1, 0.3)},
                    39: {N: stats(1, 0.5), A: stats(1, 0.5), R: stats(9, 0.7)}}
        t, _, _ = learn_thresholds(per_size)
        assert t == Thresholds((0.2, 0.5), (N, A, R))


# ----------------------------------------------------------------------- CLI


def train(tmp_path: Path, name: str, *extra: str) -> tuple[int, Path]:
    out = tmp_path / name
    rc = main(["acim-train", "--sizes", "3,5", "--trials", "1", "--duration", "30",
               "--out", str(out), "--no-progress", *extra])
    return rc, out


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ei_sim.cli.main", *args], capture_output=True,
                          text=True, cwd=ROOT, timeout=300)


class TestTrainCli:
    def test_tiny_budget_writes_a_loadable_deterministic_file(self, tmp_path, capsys):
        rc, out = train(tmp_path, "a.json", "--workers", "1")
        assert rc == 0
        first = out.read_bytes()
        t = load_thresholds(str(out))
        prov = t.provenance
        assert prov["sizes"] == [3, 5] and prov["seeds"] == [7000] and prov["duration_s"] == 30.0
        assert prov["command"] == (f"ei-forage acim-train --sizes 3,5 --seeds 7000 --duration 30 "
                                   f"--out {out} --workers 1 --world teambots")
        rows = prov["variants"]["fuel_aware"]["results"]
        assert {(r["robots"], r["method"]) for r in rows} == {(s, m.label) for s in (3, 5) for m in Method}
        assert prov["variants"]["fuel_aware"]["cost_scenario"] == "known"
        assert prov["variants"]["fuel_unaware"]["cost_scenario"] == "none"

        rc, _ = train(tmp_path, "a.json", "--workers", "1")
        assert rc == 0 and out.read_bytes() == first  # same output twice

        rc, out2 = train(tmp_path, "b.json", "--workers", "2")
        assert rc == 0
        a, b = json.loads(first), json.loads(out2.read_text())
        for key in ("fuel_aware", "fuel_unaware"):
            assert a[key] == b[key]
        a["provenance"].pop("command"), b["provenance"].pop("command")
        assert a["provenance"] == b["provenance"]
        assert "fuel_aware:" in capsys.readouterr().out

    @pytest.mark.parametrize("args", [
        ["--sizes", "3,x"], ["--sizes", "0,3"], ["--sizes", "3,3"], ["--trials", "0"],
        ["--workers", "0"], ["--duration", "-5"], ["--duration", "inf"], ["--seeds", "1,a"],
        ["--trials", "2", "--seeds", "1,2,3"], ["--sizes", "3,500"],
        ["--set", "acim.window_s=0"], ["--out", "/nonexistent-dir/x.json"], ["--bogus"],
    ])
    def test_bad_flags_one_line_exit_2(self, args, capsys):
        assert main(["acim-train", *args]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("ei-forage")


class TestSimWithAcim:
    def test_sim_acim_runs_with_the_shipped_table(self):
        assert main(["sim", "--robots", "5", "--selector", "acim", "--duration", "20",
                     "--no-progress"]) == 0

    def test_sim_uses_the_given_table(self, tmp_path, capsys):
        path = write(tmp_path, table([], ["aggression"], {"bounds": [], "methods": ["repel"]}))
        for selector, method in (("acim", "aggression"), ("acim-nofuel", "repel")):
            assert main(["sim", "--robots", "8", "--selector", selector, "--duration", "30",
                         "--json", "--no-progress", "--set", f'acim.thresholds_file="{path}"']) == 0
            s = json.loads(capsys.readouterr().out)
            assert s["conflicts"] > 0 and s["method_uses"][method] == s["conflicts"]

    def test_missing_thresholds_file_is_exit_2_one_line(self):
        r = cli("sim", "--selector", "acim", "--duration", "5", "--set",
                'acim.thresholds_file="missing.json"')
        assert r.returncode == 2
        assert r.stderr.count("\n") == 1 and "missing.json" in r.stderr
        assert "Traceback" not in r.stderr


def test_acim_core_needs_no_ros(tmp_path):
    code = ("import sys; sys.modules['rclpy'] = None; "
            "import ei_coordination.selectors.acim as a; print(a.VARIANTS['acim'])")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "fuel_aware"
