"""What the project's own bytecode saves at every process start (issue 33).

An editable install has no ``__pycache__`` of the project's modules until Python writes
one at the first import, and where ``PYTHONDONTWRITEBYTECODE`` is set (as on our CI host)
it never does: every process compiles about seventy modules from source again.  The
install (``make``) therefore runs ``python -m compileall src``.  This script times CLI
commands in alternating rounds with that bytecode in place and moved aside (the writing
switched off in both, so neither round changes the other), and puts it back at the end,
also when interrupted::

    python scripts/bench_startup.py --rounds 5 --runs 5
    python scripts/bench_startup.py --floor --rounds 3 --runs 5

``--floor`` times instead what no code of ours can go below (an empty interpreter, and
one that imports numba and runs one cached kernel) beside the 20-minute 5-robot trial,
whose TeamBots 2.0 time ``scripts/teambots_check.py`` prints.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COMMANDS = {
    "sim 5 robots 0.1 s": ["sim", "--robots", "5", "--duration", "0.1", "--no-progress"],
    "launch 3 robots 5 s": ["launch", "--robots", "3", "--duration", "5"],
}


#: the floor of any process that runs a numba kernel: numba imported and one cached
#: kernel loaded (its registries filled), nothing of the project (``--floor``)
FLOOR_KERNEL = """import numba
@numba.njit(cache=True)
def total(x):
    return x.sum()
"""
FLOOR_RUN = "import numpy as np, floor_kernel; floor_kernel.total(np.ones(3))"


def _caches() -> list[Path]:
    return sorted(p for p in (ROOT / "src").rglob("__pycache__") if p.is_dir())


def _timed(args: list[str], env: dict) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "ei_sim.cli.main", *args], env=env, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--runs", type=int, default=5, help="runs of each command a round")
    ap.add_argument("--floor", action="store_true",
                    help="instead: a 20-minute 5-robot trial against a process that only "
                         "imports numba and runs one cached kernel, and an empty one")
    a = ap.parse_args()
    if a.floor:
        return floor(a.rounds, a.runs)
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(ROOT / "src")], check=True,
                   stdout=subprocess.DEVNULL)
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    aside = Path(tempfile.mkdtemp(prefix="ei_bytecode_"))
    moved: list[tuple[Path, Path]] = []
    times: dict[tuple[str, str], list[float]] = {}
    try:
        for r in range(a.rounds):
            for variant in ("bytecode", "source"):
                if variant == "source":
                    for i, cache in enumerate(_caches()):
                        moved.append((cache, aside / str(i)))
                        shutil.move(cache, aside / str(i))
                for name, args in COMMANDS.items():
                    runs = [_timed(args, env) for _ in range(a.runs)]
                    times.setdefault((name, variant), []).append(statistics.median(runs))
                    print(f"round {r + 1} {variant:8s} {name}: median {statistics.median(runs):.3f} s"
                          f" (min {min(runs):.3f})", flush=True)
                while moved:
                    cache, there = moved.pop()
                    shutil.move(there, cache)
    finally:
        while moved:
            cache, there = moved.pop()
            shutil.move(there, cache)
        shutil.rmtree(aside, ignore_errors=True)
    for name in COMMANDS:
        b, s = (statistics.median(times[(name, v)]) for v in ("bytecode", "source"))
        print(f"{name}: {b:.3f} s with the bytecode, {s:.3f} s from source "
              f"({s - b:+.3f} s, the median of {a.rounds} round medians)")
    return 0


def floor(rounds: int, runs: int) -> int:
    """What no change of the project's own code can go below: the start of an empty
    interpreter in the venv (the ROS wheels' ``.pth`` re-executes it once) and of one that
    imports numba and runs a cached kernel, beside the 20-minute 5-robot trial."""
    with tempfile.TemporaryDirectory(prefix="ei_floor_") as tmp:
        Path(tmp, "floor_kernel.py").write_text(FLOOR_KERNEL)
        env = {**os.environ, "PYTHONPATH": tmp, "NUMBA_CACHE_DIR": tmp}
        kinds = {
            "python -c pass": [sys.executable, "-c", "pass"],
            "numba + one cached kernel": [sys.executable, "-c", FLOOR_RUN],
            "sim 5 robots 1200 s": [sys.executable, "-m", "ei_sim.cli.main", "sim", "--robots",
                                    "5", "--duration", "1200", "--no-progress"],
        }
        subprocess.run(kinds["numba + one cached kernel"], env=env, check=True)  # the cache
        times: dict[str, list[float]] = {k: [] for k in kinds}
        for r in range(rounds):
            for name, cmd in kinds.items():
                walls = []
                for _ in range(runs):
                    t0 = time.perf_counter()
                    subprocess.run(cmd, env=env if name != "sim 5 robots 1200 s" else None,
                                   check=True, stdout=subprocess.DEVNULL,
                                   stderr=subprocess.DEVNULL)
                    walls.append(time.perf_counter() - t0)
                times[name].append(statistics.median(walls))
                print(f"round {r + 1} {name}: median {statistics.median(walls):.3f} s "
                      f"(min {min(walls):.3f})", flush=True)
        for name, med in times.items():
            print(f"{name}: {statistics.median(med):.3f} s (the median of {rounds} round medians)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
