"""A few seeded fuzz cases of each category in every test run (issue 14): random configs
and --set values, byte flips and cuts of a real bag, random game files.  Each must end in
exit 0 with a possible result or exit 2 with one line, never a traceback, within
``fuzz.CASE_SECONDS``.  The longer run: ``.venv/bin/python scripts/fuzz.py --cases 500``."""

from __future__ import annotations

import logging

import pytest

from support.helpers import load_script

@pytest.fixture(scope="module")
def fuzz():
    return load_script("fuzz", "ei_fuzz")


def _quietly(fuzz, cases: int, seed: int, category: str):
    """One category's tally, with the logging its hostile cases provoke silenced."""
    logging.disable(logging.WARNING)
    try:
        return fuzz.run(cases, seed=seed, only={category})[category]
    finally:
        logging.disable(logging.NOTSET)


@pytest.mark.parametrize("category, cases", [("config", 40), ("bag", 30), ("game", 20)])
def test_fuzz_cases_end_in_a_result_or_one_line(fuzz, category, cases):
    tally = _quietly(fuzz, cases, 11, category)
    assert tally.tried == cases and not tally.failures, tally.failures
    assert tally.ok > 0 and tally.refused > 0  # both outcomes are exercised


@pytest.mark.parametrize("category, cases, ran", [("replay", 10, 10), ("graph", 20, 2)])
def test_fuzz_replay_and_a_stranger_on_the_bus(fuzz, ros_domain, category, cases, ran):
    """Damaged bags played by replay end in a result or one line; a stranger publishing
    random and mutated messages on a live run's topics leaves its result the headless one
    (``graph`` runs ``cases // 10`` trials)."""
    tally = _quietly(fuzz, cases, 5, category)
    assert tally.tried == ran and not tally.failures, tally.failures
    assert tally.ok > 0
