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
whose TeamBots 2.0 time ``scripts/teambots_check.py`` prints.  ``--numba`` measures
what ``ei_coordination.numba_startup`` saves: the CPU seconds of a process that imports
our package and runs one cached kernel, with the imports numba does not need refused and,
in the alternate round, allowed (the finder removed first)::

    python scripts/bench_startup.py --numba --rounds 5 --runs 9

``--refresh`` measures the other half of ``numba_startup``: cached kernels loaded without
numba's typing and lowering registries, against ``EI_FORAGING_NUMBA_REFRESH=eager``
(numba's own load, the registries refreshed first), in CPU seconds, for the commands
above and the 20-minute 5-robot trial::

    python scripts/bench_startup.py --refresh --rounds 5 --runs 5
"""

from __future__ import annotations

import argparse
import contextlib
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "ei_sim.cli.main"]
COMMANDS = {
    "sim 5 robots 0.1 s": CLI + ["sim", "--robots", "5", "--duration", "0.1", "--no-progress"],
    "launch 3 robots 5 s": CLI + ["launch", "--robots", "3", "--duration", "5"],
}
TRIAL_5 = CLI + ["sim", "--robots", "5", "--duration", "1200", "--no-progress"]

#: the floor of any process that runs a numba kernel: numba imported and one cached
#: kernel loaded (its registries filled), nothing of the project (``--floor``)
FLOOR_KERNEL = """import numba
@numba.njit(cache=True)
def total(x):
    return x.sum()
"""
FLOOR_RUN = "import numpy as np, floor_kernel; floor_kernel.total(np.ones(3))"


def _median_wall(cmd: list[str], env: dict | None, runs: int) -> tuple[float, float]:
    """(median, min) wall seconds of ``runs`` runs of ``cmd``."""
    walls = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls), min(walls)


@contextlib.contextmanager
def _bytecode_aside():
    """The project's ``__pycache__`` directories moved to a temporary folder, and back
    afterwards, also when interrupted."""
    aside = Path(tempfile.mkdtemp(prefix="ei_bytecode_"))
    moved = []
    try:
        for i, cache in enumerate(sorted(p for p in (ROOT / "src").rglob("__pycache__")
                                         if p.is_dir())):
            shutil.move(cache, aside / str(i))
            moved.append((cache, aside / str(i)))
        yield
    finally:
        for cache, there in reversed(moved):
            shutil.move(there, cache)
        shutil.rmtree(aside, ignore_errors=True)


def _round(r: int, label: str, cases: dict, runs: int, times: dict) -> None:
    """One round of every case (name -> (command, environment)), printed as it goes."""
    for name, (cmd, env) in cases.items():
        median, best = _median_wall(cmd, env, runs)
        times.setdefault((name, label), []).append(median)
        print(f"round {r + 1} {label:8s} {name}: median {median:.3f} s (min {best:.3f})",
              flush=True)


def bytecode(rounds: int, runs: int) -> int:
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(ROOT / "src")], check=True,
                   stdout=subprocess.DEVNULL)
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    cases = {name: (cmd, env) for name, cmd in COMMANDS.items()}
    for cmd, _ in cases.values():  # a first run of each, so that no round pays the disk's cold reads
        _median_wall(cmd, env, 1)
    times: dict[tuple[str, str], list[float]] = {}
    for r in range(rounds):
        _round(r, "bytecode", cases, runs, times)
        with _bytecode_aside():
            _round(r, "source", cases, runs, times)
    for name in COMMANDS:
        b, s = (statistics.median(times[(name, v)]) for v in ("bytecode", "source"))
        print(f"{name}: {b:.3f} s with the bytecode, {s:.3f} s from source "
              f"({s - b:+.3f} s, the median of {rounds} round medians)")
    return 0


def floor(rounds: int, runs: int) -> int:
    """What no change of the project's own code can go below: the start of an empty
    interpreter in the venv (the ROS wheels' ``.pth`` re-executes it once) and of one that
    imports numba and runs a cached kernel, beside the 20-minute 5-robot trial."""
    with tempfile.TemporaryDirectory(prefix="ei_floor_") as tmp:
        Path(tmp, "floor_kernel.py").write_text(FLOOR_KERNEL)
        env = {**os.environ, "PYTHONPATH": tmp, "NUMBA_CACHE_DIR": tmp}
        cases = {"python -c pass": ([sys.executable, "-c", "pass"], env),
                 "numba + one cached kernel": ([sys.executable, "-c", FLOOR_RUN], env),
                 "sim 5 robots 1200 s": (TRIAL_5, None)}
        _median_wall(cases["numba + one cached kernel"][0], env, 1)  # fills the cache
        times: dict[tuple[str, str], list[float]] = {}
        for r in range(rounds):
            _round(r, "floor", cases, runs, times)
        for name in cases:
            print(f"{name}: {statistics.median(times[(name, 'floor')]):.3f} s "
                  f"(the median of {rounds} round medians)")
    return 0


def _median_cpu(cmd: list[str], runs: int, env: dict | None = None) -> float:
    """The median CPU seconds (user + system, the process and its children) of ``runs``
    runs of ``cmd``: on a shared host less noisy than the wall."""
    cpus = []
    for _ in range(runs):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
    return statistics.median(cpus)


def numba_start(rounds: int, runs: int) -> int:
    """A process running one cached kernel of ours, numba's needless imports refused to it
    and allowed, alternating."""
    head = "import sys, ei_coordination.numba_startup as s; "
    tail = ("; import numpy as np; from ei_coordination.geometry import wrap; "
            "wrap(4.0); "
            "assert ('scipy.linalg' in sys.modules) == ('coverage' in sys.modules) == {}")
    cases = {"refused": [sys.executable, "-c", head + "pass" + tail.format(False)],
             "allowed": [sys.executable, "-c", head + "s.uninstall()" + tail.format(True)]}
    for cmd in cases.values():  # a first run of each: no round pays the disk's cold reads
        _median_cpu(cmd, 1)
    times: dict[str, list[float]] = {name: [] for name in cases}
    for r in range(rounds):
        for name in (cases if r % 2 == 0 else reversed(cases)):
            times[name].append(_median_cpu(cases[name], runs))
            print(f"round {r + 1} imports {name}: median {times[name][-1]:.3f} CPU-s", flush=True)
    refused, allowed = (statistics.median(times[n]) for n in ("refused", "allowed"))
    print(f"one cached kernel of ours: {refused:.3f} CPU-s with coverage and scipy.linalg "
          f"refused to numba, {allowed:.3f} CPU-s with them allowed ({allowed - refused:+.3f} "
          f"CPU-s, the median of {rounds} round medians)")
    return 0


def refresh(rounds: int, runs: int) -> int:
    """Every command of :data:`COMMANDS` and the 5-robot trial, its cached kernels loaded
    without numba's registries ("lazy", the default) and with them ("eager"), alternating."""
    eager = {**os.environ, "EI_FORAGING_NUMBA_REFRESH": "eager"}
    lazy = {k: v for k, v in os.environ.items() if k != "EI_FORAGING_NUMBA_REFRESH"}
    commands = {**COMMANDS, "sim 5 robots 1200 s": TRIAL_5}
    for cmd in commands.values():  # a first run of each: the cache filled, the disk warm
        _median_cpu(cmd, 1, lazy)
    times: dict[tuple[str, str], list[float]] = {}
    for r in range(rounds):
        order = (("lazy", lazy), ("eager", eager))
        for label, env in (order if r % 2 == 0 else reversed(order)):
            for name, cmd in commands.items():
                times.setdefault((name, label), []).append(_median_cpu(cmd, runs, env))
                print(f"round {r + 1} {label:5s} {name}: median "
                      f"{times[(name, label)][-1]:.3f} CPU-s", flush=True)
    for name in commands:
        a, b = (statistics.median(times[(name, v)]) for v in ("lazy", "eager"))
        print(f"{name}: {a:.3f} CPU-s without numba's registries, {b:.3f} CPU-s with them "
              f"({b - a:+.3f} CPU-s, the median of {rounds} round medians)")
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--runs", type=int, default=5, help="runs of each command a round")
    ap.add_argument("--floor", action="store_true",
                    help="instead: a 20-minute 5-robot trial against a process that only "
                         "imports numba and runs one cached kernel, and an empty one")
    ap.add_argument("--numba", action="store_true",
                    help="instead: a cached kernel's process with and without the imports "
                         "ei_coordination.numba_startup refuses to numba, in CPU seconds")
    ap.add_argument("--refresh", action="store_true",
                    help="instead: commands with their cached kernels loaded without numba's "
                         "registries and with them (EI_FORAGING_NUMBA_REFRESH=eager), in CPU "
                         "seconds")
    a = ap.parse_args()
    if not (1 <= a.rounds <= 100 and 1 <= a.runs <= 100):
        print("bench_startup.py: --rounds and --runs must be in [1, 100]", file=sys.stderr)
        return 2
    if a.numba:
        return numba_start(a.rounds, a.runs)
    if a.refresh:
        return refresh(a.rounds, a.runs)
    return floor(a.rounds, a.runs) if a.floor else bytecode(a.rounds, a.runs)


if __name__ == "__main__":
    sys.exit(main())
