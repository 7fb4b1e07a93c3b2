#!/usr/bin/env python3
"""The EI game and the aligned game of the same runs, side by side (docs/aei.md).

For each group size and selector, runs ``ei-forage sim --events`` for the seeds, then
``ei-forage game`` on those events files together (the EI game, Table III, and beside it
the aligned game, both payoffs minus the pair's total EI), and keeps each report as
printed (``game_<selector>_<robots>.txt``, with its stderr warnings at the end) in
``--out``, with the commands in ``commands.txt``.

Run: ``.venv/bin/python scripts/aei_game.py [--robots 15 39] [--selectors ei aei]
[--seeds 1-10] --out docs/results/aei/game``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

CLI = [sys.executable, "-m", "ei_sim.cli.main"]


def seeds(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, nargs="+", default=[15, 39])
    ap.add_argument("--selectors", nargs="+", default=["ei", "aei"])
    ap.add_argument("--seeds", type=seeds, default=seeds("1-10"))
    ap.add_argument("--duration", type=float, default=1200.0)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    commands: list[str] = []
    with tempfile.TemporaryDirectory() as tmp:
        for sel in args.selectors:
            for n in args.robots:
                files = []
                for s in args.seeds:
                    f = Path(tmp) / f"ev_{sel}_{n}_s{s}.jsonl"
                    cmd = ["sim", "--robots", str(n), "--selector", sel, "--duration",
                           f"{args.duration:g}", "--seed", str(s), "--events", str(f)]
                    subprocess.run(CLI + cmd, check=True, capture_output=True, text=True)
                    commands.append("ei-forage " + " ".join(cmd[:-1] + [f.name]))
                    files.append(f)
                cmd = ["game", *map(str, files)]
                p = subprocess.run(CLI + cmd, capture_output=True, text=True)
                if p.returncode != 0:
                    print(p.stderr, file=sys.stderr)
                    return p.returncode
                commands.append("ei-forage game " + " ".join(f.name for f in files)
                                + f" > game_{sel}_{n}.txt")
                text = p.stdout + ("\n# stderr\n" + p.stderr if p.stderr.strip() else "")
                (args.out / f"game_{sel}_{n}.txt").write_text(text)
                print(f"{sel} {n}: done", flush=True)
    (args.out / "commands.txt").write_text("\n".join(commands) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
