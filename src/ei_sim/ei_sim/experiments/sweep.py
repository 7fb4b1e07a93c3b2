"""``ei-forage sweep``: run a declarative batch of trials in parallel, crash-safely.

The unit of work is one trial, a pure function of (config, seed) (the runner's
determinism contract), so a sweep is embarrassingly parallel and a result row is the
same whichever process, machine or executor produced it.  Two executors run the same
function :func:`run_one`: local worker processes (``concurrent.futures`` with the
*spawn* start method: the parent may hold threads - tqdm's monitor, Dask's event loop -
and forking a threaded process is unsafe), or a Dask cluster (``--scheduler``).

Crash safety is the point of the results table's design.  Each finished trial is one
CSV row appended, flushed and fsynced *at once* by the parent, so a sweep killed at
any moment (even SIGKILL) keeps every trial that finished; at worst the last line is
torn, and ``--resume`` cuts that partial row off, reads the keys of the rows that
remain and runs only the missing trials.  The file is in completion order; whoever
compares tables sorts them (the analysis sorts by point, then seed).

Files in the output directory:

* ``results.csv``: one row per trial: every config field (dotted names), the config
  hash, the seed and every metric of ``ei-forage sim --json``; ``delivered_at`` becomes
  one column per checkpoint (``delivered_at_600``), ``method_uses`` one per method.
* ``spec.toml`` / ``spec.yaml``: the spec text as run, so that the sweep can be rerun
  even if the preset it came from changes later.
* ``sweep.json``: what was planned (points, seeds, config hash) and one record per
  invocation (the exact command, executor, trials run, wall time).
* ``failures.log``: only if a trial raised: its key and traceback (it gets no row, so
  ``--resume`` retries it).
"""

from __future__ import annotations

import csv
import io
import json
import multiprocessing
import multiprocessing.connection
import os
import signal
import sys
import threading
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Sequence

from ei_coordination.config import TrialConfig, flatten
from ei_msgs_py.records import Method

from ei_sim.world.summary import REGIME_FIELDS, TrialSummary
from ei_sim.experiments.spec import (
    SpecError,
    SweepSpec,
    Trial,
    trial_key,
    uses_thresholds,
)

RESULTS = "results.csv"
META = "sweep.json"
FAILURES = "failures.log"
META_FORMAT = "ei-foraging/sweep/1"

#: Columns that identify a trial (the --resume key), in key order.
KEY_COLUMNS = ("robots", "selector", "cost.scenario", "seed", "config_hash")

#: Default time to wait for a Dask scheduler (and for its first worker).
CONNECT_TIMEOUT_S = 5.0


# ------------------------------------------------------------------ results rows


def columns(base: TrialConfig) -> list[str]:
    """The results table's header for a sweep whose shared config is ``base``.

    Config fields first (they are the same names for every point), then the trial's
    identity, then the metrics in the order ``ei-forage sim --json`` defines them.
    """
    cols = list(flatten(base).keys())
    cols += ["config_hash", "seed", "cost", "pucks_delivered"]
    cols += [f"delivered_at_{label}" for label in base.checkpoint_ticks()]
    cols += ["conflicts", "fuel_spent"]
    cols += [f"method_uses_{m.label}" for m in Method]
    cols += ["dead_robots", "events_digest"]
    cols += list(REGIME_FIELDS)
    return cols


def cell(value: Any) -> str:
    """One CSV cell.  Floats use ``repr`` (shortest round-trip form), so a value read
    back parses to the identical float; lists (the checkpoints) are JSON."""
    if value is None:  # e.g. delivered_at of a checkpoint the trial did not reach
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return json.dumps([float(v) if isinstance(v, float) else v for v in value])
    return str(value)


def make_row(cfg: TrialConfig, seed: int, chash: str, summary: TrialSummary) -> list[str]:
    """The row of one trial, as the strings written to the CSV (so every executor
    produces byte-identical rows)."""
    for k, v in (("robots", cfg.robots), ("selector", cfg.selector),
                 ("cost", cfg.cost.scenario), ("seed", seed)):
        if getattr(summary, k) != v:  # a mismatch would mean the row describes another trial
            raise RuntimeError(f"summary field {k}={getattr(summary, k)!r} does not match the trial's {v!r}")
    values: list[Any] = list(flatten(cfg).values())
    values += [chash, seed, summary.cost, summary.pucks_delivered]
    values += [summary.delivered_at.get(label) for label in cfg.checkpoint_ticks()]  # None: past the end
    values += [summary.conflicts, float(summary.fuel_spent)]
    values += [summary.method_uses[m.label] for m in Method]
    values += [summary.dead_robots, summary.events_digest]
    values += [getattr(summary, f) for f in REGIME_FIELDS]  # None: a summary made without them
    return [cell(v) for v in values]


def row_key(header: Sequence[str], row: Sequence[str]) -> tuple[str, str, str, str, str]:
    idx = [header.index(c) for c in KEY_COLUMNS]
    return trial_key(*(row[i] for i in idx))


@dataclass
class Table:
    """A results table as read from disk."""

    header: list[str] | None
    rows: list[list[str]]
    torn_bytes: int = 0  # a partial last line (not ending in a newline), ignored
    good_bytes: int = 0  # length of the file up to the last complete line


def read_table(path: Path) -> Table:
    """Read ``results.csv``, tolerating a torn last line (a row cut by SIGKILL).

    Only the last line may be partial; any other damage (a complete line with the
    wrong number of fields) is reported, because it cannot come from a crash of our
    writer and silently dropping it would hide a real problem.
    """
    data = path.read_bytes()
    end = data.rfind(b"\n") + 1
    torn = len(data) - end
    text = data[:end].decode("utf-8", errors="replace")
    reader = csv.reader(io.StringIO(text, newline=""))
    lines = list(reader)
    if not lines:
        return Table(None, [], torn, end)
    header, rows = lines[0], lines[1:]
    for i, r in enumerate(rows, 2):
        if len(r) != len(header):
            raise SpecError(f"{path} is damaged at line {i}: {len(r)} fields, the header has "
                            f"{len(header)}")
    return Table(header, rows, torn, end)


class ResultsWriter:
    """Append-only writer: one row, one flush, one fsync.

    The parent process is the only writer, so rows never interleave; fsync after every
    row bounds what a crash (even of the machine) can lose to the row being written.
    """

    def __init__(self, path: Path, header: list[str], *, write_header: bool):
        self.path = path
        self.f = open(path, "a", newline="", encoding="utf-8")
        self.w = csv.writer(self.f, lineterminator="\n")
        if write_header:
            self.append(header)

    def append(self, row: Sequence[str]) -> None:
        self.w.writerow(row)
        self.f.flush()
        os.fsync(self.f.fileno())

    def close(self) -> None:
        self.f.close()

    def __enter__(self) -> "ResultsWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ------------------------------------------------------------------ the worker


@dataclass
class Outcome:
    """What a worker sends back: the row, and timing kept out of the row (wall time
    differs between runs; the row must not)."""

    key: tuple[str, str, str, str, str]
    row: list[str]
    wall_s: float
    worker: str


def run_one(trial: Trial, thresholds: object | None = None) -> Outcome:
    """Run one trial and format its row: the one function every executor calls.

    ``thresholds`` is the ACIM table the parent loaded (and hashed) once; it is passed
    rather than loaded here so that every worker, local or remote, uses the same one.
    """
    from ei_sim.world.runner import run_trial

    table = thresholds if uses_thresholds(trial.cfg.selector) else None
    t0 = time.perf_counter()
    result = run_trial(trial.cfg, trial.seed, thresholds=table)
    row = make_row(trial.cfg, trial.seed, trial.config_hash, result.summary)
    return Outcome(trial.key, row, time.perf_counter() - t0, f"{os.uname().nodename}:{os.getpid()}")


def _worker_init() -> None:
    """Set up a local worker process.

    Ctrl-C goes to the whole process group: workers ignore it and let the parent decide
    (it lets running trials finish and records them).  And a worker must not outlive a
    parent killed with SIGKILL: it would sit on the task queue forever, so a thread
    waits on the parent's sentinel and exits the process when the parent is gone.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = multiprocessing.parent_process()
    if parent is not None:
        threading.Thread(target=_exit_with_parent, args=(parent.sentinel,), daemon=True,
                         name="exit-with-parent").start()


def _exit_with_parent(sentinel: int) -> None:
    multiprocessing.connection.wait([sentinel])
    os._exit(3)


# ------------------------------------------------------------------ executors

Done = Callable[[Trial, "Outcome | BaseException"], None]


class ProcessExecutor:
    """Local worker processes, a bounded window of submitted trials.

    One future per trial (trials take seconds, so per-task overhead of about a
    millisecond is noise, and single-trial tasks balance the load best); at most
    ``2 * workers`` are submitted at a time so that an interruption has little queued
    work to throw away.
    """

    def __init__(self, workers: int):
        self.workers = workers

    def describe(self) -> str:
        return f"processes:{self.workers}"

    def run(self, trials: Sequence[Trial], thresholds: object | None, done: Done,
            note: Callable[[str], None]) -> None:
        ctx = multiprocessing.get_context("spawn")
        pool = ProcessPoolExecutor(self.workers, mp_context=ctx, initializer=_worker_init)
        pending: dict[Future, Trial] = {}
        todo = iter(trials)
        abandoned = False
        try:
            try:
                while True:
                    while len(pending) < 2 * self.workers:
                        t = next(todo, None)
                        if t is None:
                            break
                        table = thresholds if uses_thresholds(t.cfg.selector) else None
                        pending[pool.submit(run_one, t, table)] = t
                    if not pending:
                        break
                    finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                    for f in finished:
                        self._deliver(f, pending.pop(f), done)
            except KeyboardInterrupt:
                running = [f for f in pending if not f.cancel()]
                for f in list(pending):
                    if f.cancelled():
                        pending.pop(f)
                if running:
                    note(f"interrupted: letting {len(running)} running trial(s) finish "
                         "(Ctrl-C again to abandon them)")
                    try:
                        for f in running:
                            try:
                                f.result()
                            except Exception:
                                pass
                            self._deliver(f, pending.pop(f), done)
                    except KeyboardInterrupt:
                        abandoned = True
                raise
        finally:
            if abandoned:
                for p in list(getattr(pool, "_processes", {}).values()):
                    p.terminate()
            pool.shutdown(wait=not abandoned, cancel_futures=True)

    @staticmethod
    def _deliver(f: Future, t: Trial, done: Done) -> None:
        try:
            res: Outcome | BaseException = f.result()
        except BrokenProcessPool:  # a worker died: nothing more can run in this pool
            raise
        except Exception as e:  # the trial raised in the worker: recorded, not fatal
            res = e
        done(t, res)  # outside the try: a failure to write the row is not a trial failure


class DaskExecutor:
    """The same :func:`run_one`, submitted to a Dask cluster.

    ``address`` is a scheduler address (``tcp://host:port``) or ``local``, which starts
    a ``LocalCluster`` of ``workers`` single-threaded worker processes (a trial holds
    the GIL throughout, so more threads per worker would not help).
    """

    def __init__(self, address: str, workers: int, timeout_s: float = CONNECT_TIMEOUT_S):
        self.address = address
        self.workers = workers
        self.timeout_s = timeout_s
        self.client = None
        self.cluster = None

    def describe(self) -> str:
        return f"dask:{self.address}" + (f":{self.workers}" if self.address == "local" else "")

    def connect(self) -> None:
        """Reach the scheduler and see a worker, or fail with a one-line SpecError
        before any trial is submitted."""
        import logging

        from distributed import Client, LocalCluster

        self._check_address()
        try:
            if self.address == "local":
                self.cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1,
                                            processes=True, dashboard_address=":0",  # any free port
                                            silence_logs=logging.ERROR)
                self.client = Client(self.cluster, set_as_default=False)
            else:
                self.client = Client(self.address, timeout=f"{self.timeout_s}s", set_as_default=False)
        except Exception as e:  # OSError, TimeoutError, ValueError (bad address), ...
            self.close()
            msg = str(e).splitlines()[0] if str(e) else type(e).__name__
            raise SpecError(f"cannot reach Dask scheduler {self.address!r} within "
                            f"{self.timeout_s:g} s: {msg}") from None
        try:
            self.client.wait_for_workers(1, timeout=self.timeout_s)
        except Exception:
            self.close()
            raise SpecError(f"Dask scheduler {self.address!r} has no workers (waited "
                            f"{self.timeout_s:g} s); start some with `dask worker {self.address} "
                            "--nthreads 1`") from None

    def _check_address(self) -> None:
        """Refuse a malformed address up front (a Client built on one fails slowly and
        noisily in its destructor)."""
        from distributed.comm.registry import backends

        if self.address == "local":
            return
        scheme, sep, rest = self.address.partition("://")
        if not sep:
            scheme, rest = "tcp", self.address  # Dask's default: host:port
        if scheme not in backends or not rest or ":" not in rest:
            raise SpecError(f"bad Dask scheduler address {self.address!r}: expected "
                            "tcp://host:port (or 'local' for a local cluster)")

    def run(self, trials: Sequence[Trial], thresholds: object | None, done: Done,
            note: Callable[[str], None]) -> None:
        from distributed import as_completed

        assert self.client is not None, "connect() first"
        # The thresholds travel once to every worker, not with every task.
        shared = self.client.scatter(thresholds, broadcast=True) if thresholds is not None else None
        # Largest groups get the highest priority: the longest trials start first.
        futures = {self.client.submit(run_one, t, shared if uses_thresholds(t.cfg.selector) else None,
                                      pure=False, priority=t.cfg.robots): t for t in trials}
        try:
            for f in as_completed(list(futures), loop=self.client.loop):
                try:
                    res: Outcome | BaseException = f.result()
                except Exception as e:  # raised on the worker (or the worker was lost)
                    res = e
                done(futures[f], res)
        except KeyboardInterrupt:
            self.client.cancel(list(futures))
            raise

    def close(self) -> None:
        for name in ("client", "cluster"):  # the client first: it talks to the cluster
            part = getattr(self, name)
            if part is not None:
                try:
                    part.close()
                except Exception:
                    pass
                setattr(self, name, None)


# ------------------------------------------------------------------ the sweep


class SweepAborted(RuntimeError):
    """The executor broke mid-sweep (a worker process died); finished rows are safe."""


@dataclass
class SweepRun:
    """What one invocation did (also recorded in sweep.json)."""

    planned: int
    already_done: int
    ran: int = 0
    failed: int = 0
    wall_s: float = 0.0
    interrupted: bool = False
    extra_rows: int = 0  # rows of the table that are not points of this spec
    walls: list[tuple[Trial, float]] = field(default_factory=list)

    @property
    def rate(self) -> float:
        return self.ran / self.wall_s if self.wall_s > 0 else float("nan")


def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def plan(spec: SweepSpec, out: Path, resume: bool) -> tuple[list[Trial], int, int]:
    """(trials to run, trials already in the table, rows not in this spec).

    Refuses to append to an existing table without ``--resume`` (so a second run never
    silently doubles the data) and refuses to resume a table made with other settings.
    """
    path = out / RESULTS
    trials = spec.trials()
    if not path.exists() or path.stat().st_size == 0:
        return _by_size(trials), 0, 0
    if not resume:
        raise SpecError(f"{path} already exists; pass --resume to complete it, or choose another --out")
    table = read_table(path)
    if table.header is None:
        return _by_size(trials), 0, 0
    expected = columns(spec.base)
    if table.header != expected:
        raise SpecError(f"{path} has other columns than this sweep writes (another version of the "
                        "project or another checkpoint list); choose another --out")
    keys = {row_key(table.header, r) for r in table.rows}
    ours = {h for v in spec.all_variants for h in (v.config_hash, v.acim_hash)}
    other = {k[4] for k in keys} - ours
    if other:
        raise SpecError(f"{path} holds trials made with other settings (config hash "
                        f"{', '.join(sorted(other))}; this sweep {', '.join(sorted(ours))}): the "
                        "overrides, trial length, checkpoints, ACIM thresholds or the project's "
                        "defaults differ; choose another --out")
    wanted = {t.key for t in trials}
    todo = [t for t in trials if t.key not in keys]
    return _by_size(todo), len(trials) - len(todo), len(keys - wanted)


def _by_size(trials: list[Trial]) -> list[Trial]:
    """Largest groups first (longest trials first keeps the last minutes of a sweep
    from waiting on one straggler); stable, so the order is deterministic."""
    return sorted(trials, key=lambda t: -t.cfg.robots)


def _repair_torn(path: Path) -> int:
    """Cut a partial last row (SIGKILL mid-write) off the table; returns bytes cut."""
    if not path.exists():
        return 0
    table = read_table(path)
    if table.torn_bytes:
        with open(path, "r+b") as f:
            f.truncate(table.good_bytes)
            f.flush()
            os.fsync(f.fileno())
    return table.torn_bytes


def _write_json_atomic(path: Path, data: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=False) + "\n")
    os.replace(tmp, path)


def _load_meta(out: Path) -> dict:
    p = out / META
    try:
        return json.loads(p.read_text())
    except (OSError, ValueError):
        return {}


def run_sweep(spec: SweepSpec, out: Path, *, workers: int | None = None, scheduler: str | None = None,
              resume: bool = False, progress: bool | None = None, command: str | None = None,
              connect_timeout_s: float = CONNECT_TIMEOUT_S,
              note: Callable[[str], None] | None = None) -> SweepRun:
    """Run (or complete) a sweep into ``out``; raises :class:`SpecError` for anything
    wrong that can be known before the first trial.

    Order matters: spec checks, the existing table, the executor (a Dask scheduler may be
    unreachable) all come before anything is written, so a bad start leaves ``out`` as
    it was - except that a torn last row is cut off on ``--resume``.
    """
    say = note or (lambda m: print(f"ei-forage sweep: {m}", file=sys.stderr))
    workers = workers or default_workers()
    if workers < 1:
        raise SpecError(f"--workers must be >= 1, got {workers}")
    with SweepLock(out) as lock:
        return _run_locked(spec, out, lock, workers, scheduler, resume, progress, command,
                           connect_timeout_s, say)


class SweepLock:
    """One writer per sweep folder: an exclusive ``flock`` on the folder itself, taken
    before the table is read (when the folder exists) or as soon as it is made, and held
    until the sweep ends; a second writer is refused with one line.  The lock dies with
    its process, so a killed sweep never leaves a stale one."""

    def __init__(self, out: Path):
        self.out = out
        self.fd: int | None = None

    def acquire(self) -> None:
        if self.fd is not None or not self.out.is_dir():
            return
        import fcntl

        fd = os.open(self.out, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise SpecError(f"{self.out} is being written by another sweep right now; wait for "
                            "it to end, or choose another --out") from None
        self.fd = fd

    def __enter__(self) -> "SweepLock":
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        if self.fd is not None:
            os.close(self.fd)  # closing the descriptor releases the flock
            self.fd = None


def _run_locked(spec: SweepSpec, out: Path, lock: SweepLock, workers: int, scheduler: str | None,
                resume: bool, progress: bool | None, command: str | None,
                connect_timeout_s: float, say: Callable[[str], None]) -> SweepRun:
    todo, done_before, extra = plan(spec, out, resume)
    run = SweepRun(planned=len(spec), already_done=done_before, extra_rows=extra)
    if extra:
        say(f"{extra} row(s) in {out / RESULTS} are not trials of this spec; they are kept")

    executor: ProcessExecutor | DaskExecutor
    if scheduler:
        executor = DaskExecutor(scheduler, workers, connect_timeout_s)
        if todo:
            executor.connect()
    else:
        executor = ProcessExecutor(min(workers, max(1, len(todo))))

    try:
        return _execute(spec, out, executor, todo, run, resume=resume, progress=progress,
                        command=command, say=say, lock=lock)
    finally:
        if isinstance(executor, DaskExecutor):
            executor.close()


def _execute(spec: SweepSpec, out: Path, executor: "ProcessExecutor | DaskExecutor",
             todo: list[Trial], run: SweepRun, *, resume: bool, progress: bool | None,
             command: str | None, say: Callable[[str], None],
             lock: SweepLock | None = None) -> SweepRun:
    """The writing half of :func:`run_sweep`: files, progress bar, executor loop."""
    done_before = run.already_done
    out.mkdir(parents=True, exist_ok=True)
    if lock is not None:
        lock.acquire()  # a fresh folder: locked as soon as it exists
    path = out / RESULTS
    cut = _repair_torn(path) if resume else 0
    if cut:
        say(f"cut a partial last row ({cut} bytes) off {path}")
    (out / f"spec.{spec.fmt}").write_text(spec.text)
    meta = _load_meta(out) if resume else {}
    record = {"command": command or "", "executor": executor.describe(),
              "started": datetime.now(timezone.utc).isoformat(timespec="seconds"),
              "to_run": len(todo), "ran": 0, "failed": 0, "wall_s": 0.0, "interrupted": False}
    meta.update({"format": META_FORMAT, "name": spec.name, "description": spec.description,
                 "source": spec.source, "spec_file": f"spec.{spec.fmt}",
                 "config_hash": spec.config_hash, "acim_config_hash": spec.acim_hash,
                 "acim_thresholds_digest": spec.thresholds_digest, "planned_trials": len(spec),
                 "points": [p.label for p in spec.points],
                 "variants": [{"values": v.values, "config_hash": v.config_hash}
                              for v in spec.variants],
                 "seeds": list(spec.seeds), "duration_s": spec.duration_s,
                 "checkpoints_s": list(spec.checkpoints_s)})
    meta.setdefault("runs", []).append(record)
    _write_json_atomic(out / META, meta)

    if not todo:
        say(f"nothing to run: all {len(spec)} trials are in {path}")
        return run

    from tqdm import tqdm

    show = sys.stderr.isatty() if progress is None else progress
    bar = tqdm(initial=done_before, total=done_before + len(todo), desc=f"sweep {spec.name}", unit="trial", file=sys.stderr,
               disable=not show, smoothing=0.05, dynamic_ncols=True, mininterval=0.5)
    failures_path = out / FAILURES
    t0 = time.perf_counter()

    with ResultsWriter(path, columns(spec.base), write_header=not path.exists() or path.stat().st_size == 0) as w:
        def done(t: Trial, res: "Outcome | BaseException") -> None:
            if isinstance(res, Outcome):
                w.append(res.row)
                run.ran += 1
                run.walls.append((t, res.wall_s))
            else:
                run.failed += 1
                with open(failures_path, "a") as f:
                    tb = "".join(traceback.format_exception(res)).rstrip()
                    f.write(f"{t.point.label} seed {t.seed} (config {t.config_hash}):\n{tb}\n\n")
                bar.set_postfix(failed=run.failed, refresh=False)
            bar.update(1)

        try:
            executor.run(todo, spec.thresholds, done, say)
        except KeyboardInterrupt:
            run.interrupted = True
            raise
        except BrokenProcessPool:
            run.interrupted = True
            raise SweepAborted("a worker process died (out of memory?); finished trials are saved, "
                               "rerun with --resume") from None
        finally:
            run.wall_s = time.perf_counter() - t0
            bar.close()
            record.update(ran=run.ran, failed=run.failed, wall_s=round(run.wall_s, 3),
                          interrupted=run.interrupted)
            _write_json_atomic(out / META, meta)
    return run
