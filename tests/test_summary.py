"""The trial summary: one schema (TrialSummary), its canonical JSON, one formatter."""

from __future__ import annotations

import json
from dataclasses import replace

from ei_coordination.config import TrialConfig
from ei_sim.bags.summary import SUMMARY_FIELDS
from ei_sim.world.summary import FIELDS, RECOMPUTED_FIELDS, TrialSummary, format_summary, summarize

S = TrialSummary(seed=7, robots=3, selector="ei", cost="known", duration_s=120.0, pucks_delivered=4,
                 delivered_at={"60": 1, "120": 4}, conflicts=9, fuel_spent=1.25,
                 method_uses={"noise": 2, "aggression": 3, "repel": 4}, dead_robots=0,
                 events_digest="ab" * 32)


def test_the_json_is_the_fields_in_sorted_order():
    text = S.to_json()
    assert list(json.loads(text)) == sorted(FIELDS)
    assert json.loads(text) == S.to_dict() and text == json.dumps(S.to_dict(), sort_keys=True)
    assert SUMMARY_FIELDS == FIELDS and set(RECOMPUTED_FIELDS) < set(FIELDS)


def test_a_checkpoint_past_the_end_is_left_out_and_the_end_reported():
    cfg = replace(TrialConfig(), robots=3, duration_s=60.0, checkpoints_s=(30.0, 90.0))
    s = summarize(cfg, 1, [5, 100, 400], [], 0.0)
    assert s.delivered_at == {"30": 2, "60": 3} and s.pucks_delivered == 3


def test_one_formatter_for_a_run_and_for_a_bag():
    text = format_summary(S)
    assert text.splitlines()[0] == "3 robots, selector ei, cost known, 120 s, seed 7"
    assert "pucks delivered: 4 (60 s: 1, 120 s: 4)" in text
    lost = replace(S, seed=None, duration_s=None, delivered_at={"60": 1, "120": None})
    assert "pucks delivered: 4 (60 s: 1)" in format_summary(lost)  # a run: not reached, left out
    shown = format_summary(lost, unknown="?")  # a bag: what it cannot tell is "?"
    assert shown.splitlines()[0].endswith("? s, seed ?") and "(60 s: 1, 120 s: ?)" in shown
