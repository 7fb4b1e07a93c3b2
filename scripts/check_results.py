#!/usr/bin/env python3
"""Check that committed results still come out of the code: re-run committed sweep rows.

For each results directory (default: every ``docs/results/*/`` with a ``results.csv``),
a sample of the committed rows (``--sample K`` per directory, spread over the rows;
``--all`` for every row) is run again: each row's config is rebuilt from its own config
columns (so rows made before a default changed are checked with the settings they were
made with), its config hash recomputed (it must be the row's: the hash is what
``--resume`` and the analysis trust), and the trial run with the sweep's own
``run_one``.  A row must come out as the same CSV text, byte
for byte: deliveries at every checkpoint, conflicts, fuel, method uses, dead robots and
the events digest.  Prints one line a directory and exits 1 on any difference.

Run: ``.venv/bin/python scripts/check_results.py [DIR ...] [--sample 12 | --all]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def config_of_row(header: list[str], row: list[str], config_columns: list[str]):
    """The trial config a committed row records (every config column, as written by
    ``sweep.cell``: JSON for numbers, lists and booleans, text otherwise)."""
    from ei_coordination.config import TrialConfig, from_mapping, world_config

    nested: dict = {}
    for col in config_columns:
        raw = row[header.index(col)]
        try:
            value = json.loads(raw)
        except json.JSONDecodeError:
            value = raw
        if "." in col:
            section, key = col.split(".", 1)
            nested.setdefault(section, {})[key] = value
        else:
            nested.setdefault("trial", {})[col] = value
    # a row from before the TeamBots world (no world.model column) is the solver world's;
    # one from before the forage control system (no robot.control column) the direct world's
    name = ("solver" if "world.model" not in header else
            "direct" if "robot.control" not in header else "teambots")
    base = world_config(name, TrialConfig())
    return from_mapping(nested, base).validate()


def check_dir(d: Path, sample: int | None) -> tuple[int, int, list[str], list[str]]:
    """(rows checked, rows differing, problems, notes) for one results directory."""
    from ei_coordination.config import DENSITIES, HASH_NEUTRAL, TrialConfig, flatten
    from ei_sim.experiments.spec import Trial, config_hash, load_acim_thresholds, uses_thresholds
    from ei_sim.experiments.sweep import columns, read_table, run_one

    table = read_table(d / "results.csv")
    header = table.header
    config_columns = [c for c in flatten(TrialConfig()) if c in header]
    # a field added since, at the value that reproduces the rows made before it (its
    # default; the config hash leaves it out), is not missing
    missing = [c for c in flatten(TrialConfig()) if c not in header and c not in HASH_NEUTRAL]
    problems: list[str] = []
    notes = ([f"rows of an older schema: no column for {', '.join(missing)} (today's "
              f"defaults of {'the solver world' if 'world.model' in missing else 'its world'} "
              f"stand in; config hashes not comparable)"] if missing else [])
    rows = table.rows
    if sample is not None and sample < len(rows):
        step = len(rows) / sample
        rows = [rows[int(i * step)] for i in range(sample)]
    differ = 0
    loaded: dict[tuple, tuple] = {}
    for row in rows:
        cfg = config_of_row(header, row, config_columns)
        seed, chash = int(row[header.index("seed")]), row[header.index("config_hash")]
        table_, digest = None, ""
        if uses_thresholds(cfg.selector):
            k = (cfg.selector, cfg.acim.thresholds_file, cfg.world.model, cfg.robot.control)
            if k not in loaded:
                loaded[k] = load_acim_thresholds(cfg, cfg.selector)
            table_, digest = loaded[k]
        where = f"{cfg.cost.scenario}/{cfg.selector}/{cfg.robots}/seed {seed}"
        # a sweep at a named density hashes the density instead of the world's size
        hashes = [config_hash(cfg, digest)] + [config_hash(cfg, digest, d) for d in DENSITIES.values()]
        if not missing and chash not in hashes:
            problems.append(f"{where}: config hash {chash} recomputes as {hashes[0]}")
        got = dict(zip(columns(cfg), run_one(Trial(cfg, seed, chash), table_).row))
        old = dict(zip(header, row))
        # every column the committed row has; for a row of today's schema that is all of it
        diff = [f"{c}: {old[c]} -> {got.get(c)}" for c in header if got.get(c) != old[c]]
        if diff:
            differ += 1
            problems.append(f"{where}: " + "; ".join(diff[:4]))
    return len(rows), differ, problems, notes


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="*", type=Path)
    ap.add_argument("--sample", type=int, default=12, help="rows per directory (default 12)")
    ap.add_argument("--all", action="store_true", help="every row")
    args = ap.parse_args()
    dirs = args.dirs or sorted(p.parent for p in (ROOT / "docs" / "results").rglob("results.csv"))
    failed = False
    for d in dirs:
        t0 = time.perf_counter()
        n, differ, problems, notes = check_dir(d, None if args.all else args.sample)
        print(f"{d.relative_to(ROOT) if d.is_relative_to(ROOT) else d}: {n} rows re-run, "
              f"{n - differ} identical, {differ} different ({time.perf_counter() - t0:.0f} s)",
              flush=True)
        for p in notes + problems:
            print(f"  {p}")
        failed |= bool(problems)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
