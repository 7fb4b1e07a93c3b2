#!/usr/bin/env python3
"""Benchmark: ``ei-forage game`` on one events file as large as it accepts.

Builds an events file of ``--mib`` MiB (default: the bound, ``MAX_EVENTS_BYTES``) from
one headless trial's events (39 robots, EI, 20 minutes), copied with every copy's ticks
moved past the previous one's (so each copy is a later stretch of one long trial), runs
``ei-forage game FILE --json`` on it ``--repeat`` times (default 3) and prints, for each,
the wall time, the CPU time (user + system: what the machine's load does not inflate as
much) and the peak resident memory, beside the file's size and events.
Run: ``.venv/bin/python scripts/bench_game.py [--mib N] [--repeat R]``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ei_sim.experiments.game.empirical import MAX_EVENTS_BYTES

CLI = [sys.executable, "-m", "ei_sim.cli.main"]
TRIAL = ["--robots", "39", "--selector", "ei", "--duration", "1200", "--seed", "1"]


def build(path: Path, limit: int) -> tuple[int, int]:
    """The events file, at most ``limit`` bytes; (bytes, events)."""
    base = path.with_suffix(".base")
    subprocess.run(CLI + ["sim", *TRIAL, "--events", str(base)], check=True,
                   stdout=subprocess.DEVNULL)
    rows = [json.loads(line) for line in base.read_text().splitlines()]
    base.unlink()
    span = max(r["next_start_tick"] for r in rows) + 1
    size = n = 0
    with open(path, "w") as f:
        k = 0
        while True:
            for r in rows:
                off = k * span
                line = json.dumps(dict(r, start_tick=r["start_tick"] + off,
                                       active_end_tick=r["active_end_tick"] + off,
                                       next_start_tick=r["next_start_tick"] + off,
                                       start_s=r["start_s"] + off * 0.1), sort_keys=True) + "\n"
                if size + len(line) > limit:
                    return size, n
                f.write(line)
                size += len(line)
                n += 1
            k += 1


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mib", type=float, default=MAX_EVENTS_BYTES / 2**20)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_game_") as tmp:
        path = Path(tmp) / "events.jsonl"
        size, n = build(path, int(args.mib * 2**20))
        print(f"ei-forage game on {size / 2**20:.1f} MiB ({size} bytes, {n} events; "
              f"the bound is {MAX_EVENTS_BYTES / 2**20:g} MiB), load average "
              f"{os.getloadavg()[0]:.1f}")
        for _ in range(args.repeat):
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.monotonic()
            r = subprocess.run(["/usr/bin/time", "-f", "%M", *CLI, "game", str(path), "--json"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            wall = time.monotonic() - t0
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
            if r.returncode != 0:
                print(f"  failed ({r.returncode}): {r.stderr.strip()[:300]}")
                return 1
            rss = int(r.stderr.strip().splitlines()[-1]) / 1024
            print(f"  {wall:6.2f} s wall, {cpu:6.2f} s CPU, peak memory {rss:5.0f} MiB "
                  f"({rss * 2**20 / size:.1f}x the file)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
