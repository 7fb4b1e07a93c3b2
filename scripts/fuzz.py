#!/usr/bin/env python3
"""Fuzzing the inputs a user or a stranger controls: configs and ``--set`` values, bags
(byte flips and cuts) read by ``report`` and played by ``replay``, game files, and a
stranger node on a live run's topics (random and mutated messages; the run must still
give exactly the headless result).  Every case must end with exit status 0 and a possible
result, or exit status 2 and exactly one line on stderr, never a traceback, within a time
bound.  Seeded: the same ``--seed`` tries the same cases.

    .venv/bin/python scripts/fuzz.py --cases 500          # the longer run (minutes)
    .venv/bin/python scripts/fuzz.py --cases 20 --only config

``tests/test_fuzz.py`` runs a few cases of each category in ``make test``.  Prints, per
category, the cases tried and how they ended.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import random
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

CASE_SECONDS = 30.0  # no accepted case may take longer


@dataclass
class Tally:
    tried: int = 0
    ok: int = 0
    refused: int = 0
    failures: list[str] = field(default_factory=list)

    def line(self, name: str) -> str:
        return (f"{name}: {self.tried} cases, {self.ok} ran (exit 0), {self.refused} refused "
                f"(exit 2, one line), {len(self.failures)} failed")


def run_cli(argv: list[str]) -> tuple[int, str, str, float]:
    """``ei-forage ARGV`` in this process: (status, stdout, stderr, seconds)."""
    from ei_sim.cli import main as cli

    out, err = io.StringIO(), io.StringIO()
    t = time.monotonic()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = cli.main(argv)
        except SystemExit as e:  # argparse
            status = int(e.code or 0)
        except Exception:  # noqa: BLE001  (a crash is what the fuzzer looks for: record it)
            import traceback

            err.write(traceback.format_exc())
            status = 1
    return status, out.getvalue(), err.getvalue(), time.monotonic() - t


def judge(tally: Tally, case: str, status: int, out: str, err: str, seconds: float,
          check_ok) -> None:
    tally.tried += 1
    problem = None
    if "Traceback" in err:
        problem = "traceback"
    elif seconds > CASE_SECONDS:
        problem = f"took {seconds:.1f} s"
    elif status == 2:
        if err.count("\n") != 1 or out:
            problem = f"exit 2 with {err.count(chr(10))} stderr lines"
    elif status == 0:
        problem = check_ok(out)
    else:
        problem = f"exit status {status}"
    if problem is None:
        if status == 0:
            tally.ok += 1
        else:
            tally.refused += 1
    else:
        tally.failures.append(f"{case}: {problem}: {err.strip()[-300:]}")


# ------------------------------------------------------------------------ configs

FIELDS = ["world.dt", "world.arena_size", "world.robot_radius", "world.max_speed",
          "world.stationary_pucks", "world.moving_pucks", "world.puck_radius",
          "world.vision_range", "world.home_radius", "world.home_at", "world.model",
          "robot.conflict_range", "robot.clear_ticks", "robot.noise_angle_deg",
          "robot.repel_max_distance", "cost.fuel_capacity", "learning.rho", "learning.beta",
          "acim.window_s", "checkpoints_s", "robots", "selector", "duration_s", "no.such"]
VALUES = ["0", "-1", "1", "0.5", "3", "1e-300", "1e308", "-1e308", "nan", "inf", "-inf",
          str(2 ** 70), "1000000000", "true", '"text"', '"' + "x" * 500 + '"', "[1, 2]",
          "[nan]", "[]", "[0.5, 0.5]", "{a = 1}", "0.1", "12", '"solver"', '"ei"']


def config_case(rng: random.Random) -> list[str]:
    argv = ["sim", "--duration", str(rng.choice([0.5, 1, 2])), "--json", "--no-progress",
            "--robots", str(rng.choice([1, 2, 3, 5]))]
    if rng.random() < 0.3:
        argv += ["--world", rng.choice(["teambots", "solver", "stage", ""])]
    if rng.random() < 0.2:
        argv += ["--seed", rng.choice(["0", "-1", "7", str(2 ** 64), "x"])]
    for _ in range(rng.randint(1, 3)):
        name = rng.choice(FIELDS)
        value = rng.choice(VALUES) if rng.random() < 0.5 else PLAUSIBLE.get(name, rng.choice(VALUES))
        if callable(value):
            value = value(rng)
        argv += ["--set", f"{name}={value}"]
    return argv


#: values inside each field's range, so that half the cases run a trial
PLAUSIBLE = {
    "world.dt": lambda r: f"{r.uniform(0.01, 0.5):.4f}",
    "world.arena_size": lambda r: f"{r.uniform(3.0, 50.0):.3f}",
    "world.robot_radius": lambda r: f"{r.uniform(0.05, 0.4):.3f}",
    "world.max_speed": lambda r: f"{r.uniform(0.01, 2.0):.3f}",
    "world.stationary_pucks": lambda r: str(r.randint(0, 200)),
    "world.moving_pucks": lambda r: str(r.randint(0, 200)),
    "world.puck_radius": lambda r: f"{r.uniform(0.01, 0.2):.3f}",
    "world.vision_range": lambda r: f"{r.uniform(0.1, 10.0):.3f}",
    "world.home_at": lambda r: f"[{r.random():.3f}, {r.random():.3f}]",
    "world.model": lambda r: r.choice(['"teambots"', '"solver"']),
    "robot.conflict_range": lambda r: f"{r.uniform(0.3, 3.0):.3f}",
    "robot.clear_ticks": lambda r: str(r.randint(1, 50)),
    "robot.noise_angle_deg": lambda r: f"{r.uniform(0, 360):.1f}",
    "robot.repel_max_distance": lambda r: f"{r.uniform(0.3, 5):.3f}",
    "cost.fuel_capacity": lambda r: f"{r.uniform(1, 1000):.1f}",
    "learning.rho": lambda r: f"{r.uniform(0.01, 1):.3f}",
    "learning.beta": lambda r: f"{r.random():.3f}",
    "acim.window_s": lambda r: f"{r.uniform(1, 100):.1f}",
    "checkpoints_s": lambda r: f"[{r.uniform(0, 2):.2f}]",
    "selector": lambda r: '"' + r.choice(["ei", "rnd", "noise", "repel", "acim", "ei-nofuel"]) + '"',
}


def _sim_ok(out: str):
    try:
        s = json.loads(out)
    except json.JSONDecodeError:
        return "exit 0 without a JSON summary"
    if not 0 <= s["pucks_delivered"]:
        return "negative deliveries"
    return None


def fuzz_configs(rng: random.Random, cases: int, tally: Tally) -> None:
    for _ in range(cases):
        argv = config_case(rng)
        status, out, err, secs = run_cli(argv)
        judge(tally, " ".join(argv), status, out, err, secs, _sim_ok)


# --------------------------------------------------------------------------- bags


def damage(rng: random.Random, data: bytes, cut: float) -> tuple[bytes, str]:
    """A damaged copy of a bag and what was done to it: cut short (with probability
    ``cut``), else 1-8 bytes flipped."""
    damaged = bytearray(data)
    if rng.random() < cut:
        damaged = damaged[:rng.randrange(0, len(data))]
        return bytes(damaged), f"cut at {len(damaged)}"
    spots = [rng.randrange(len(data)) for _ in range(rng.randint(1, 8))]
    for at in spots:
        damaged[at] ^= rng.randrange(1, 256)
    return bytes(damaged), f"flipped {spots}"


def fuzz_bags(rng: random.Random, cases: int, tally: Tally, bag: Path, delivered: int,
              workdir: Path, zbag: Path | None = None) -> None:
    """Damaged copies of the bag, every other case of the zstd-compressed bag (``zbag``,
    the same run, the recorder's compression) when given: a flip inside a compressed
    chunk reaches the decompressor before any CRC."""
    plain = bag.read_bytes()
    packed = zbag.read_bytes() if zbag is not None else plain
    for k in range(cases):
        data, kind = (packed, "zstd bag: ") if k % 2 else (plain, "")
        damaged, what = damage(rng, data, cut=0.3)
        what = kind + what
        path = workdir / f"fuzz{k}.mcap"
        path.write_bytes(damaged)

        def ok(out: str, delivered=delivered):
            try:
                s = json.loads(out)
            except json.JSONDecodeError:
                return "exit 0 without a JSON summary"
            if not 0 <= s["pucks_delivered"] <= delivered:
                return f"{s['pucks_delivered']} pucks delivered (the run delivered {delivered})"
            return None

        status, out, err, secs = run_cli(["report", str(path), "--no-plots", "--json",
                                          "--out", str(workdir / f"r{k}")])
        judge(tally, what, status, out, err, secs, ok)


# --------------------------------------------------------------------------- games

CELLS = [0, 1, -1, 0.5, 1e12, 1e308, float("nan"), float("inf"), "x", None, True, [1]]


def fuzz_games(rng: random.Random, cases: int, tally: Tally, workdir: Path) -> None:
    for k in range(cases):
        m, n = rng.randint(1, 10), rng.randint(1, 10)
        hostile = rng.random() < 0.5

        def cell():
            return rng.choice(CELLS) if hostile and rng.random() < 0.1 else rng.uniform(-5, 5)
        game = {"row": [[cell() for _ in range(n)] for _ in range(m)],
                "col": [[cell() for _ in range(n)] for _ in range(m)]}
        if hostile and rng.random() < 0.3:
            game["row"] = game["row"][:-1]
        path = workdir / f"game{k}.json"
        text = json.dumps(game, allow_nan=True)
        if hostile and rng.random() < 0.3:
            text = text[:rng.randrange(len(text) + 1)]
        path.write_text(text)
        argv = ["game", "--matrix", str(path), "--json", "--rounds", str(rng.choice([10, 500, 2000])),
                "--sweep-betas", "none"]
        status, out, err, secs = run_cli(argv)

        def ok(out: str):
            try:
                json.loads(out)
            except json.JSONDecodeError:
                return "exit 0 without JSON"
            return None

        judge(tally, f"{m}x{n} game", status, out, err, secs, ok)


def fuzz_replays(rng: random.Random, cases: int, tally: Tally, bag: Path, workdir: Path) -> None:
    """Damaged bags played by ``ei-forage replay`` (in this process, on the ROS domain of
    the environment: the caller isolates it)."""
    data = bag.read_bytes()
    for k in range(cases):
        damaged, what = damage(rng, data, cut=0.4)
        what = f"replay, {what}"
        path = workdir / f"replay{k}.mcap"
        path.write_bytes(damaged)
        argv = ["replay", str(path), "--quiet", "--rate", "1000", "--delay", "0"]
        status, out, err, secs = run_cli(argv)
        judge(tally, what, status, out, err, secs, lambda out: None)


# ------------------------------------------------------------------ a stranger on the bus


def _random_message(rng: random.Random, good: bytes) -> bytes:
    """Random bytes, or a well-formed message with a few bytes flipped, cut or grown."""
    r = rng.random()
    if r < 0.2:
        return bytes(rng.randrange(256) for _ in range(rng.randrange(0, 200)))
    data = bytearray(good)
    if r < 0.4:
        return bytes(data[:rng.randrange(len(data) + 1)])
    if r < 0.5:
        return bytes(data) + bytes(rng.randrange(256) for _ in range(rng.randrange(1, 64)))
    for _ in range(rng.randint(1, 6)):
        data[rng.randrange(len(data))] ^= rng.randrange(1, 256)
    return bytes(data)


def fuzz_graph(rng: random.Random, cases: int, tally: Tally) -> None:
    """Each case a short lockstep run in this process with a stranger node publishing
    random and mutated commands, telemetry and observations on the robots' topics
    (well-formed ones too, with another run's token): the run must end, exactly as the
    headless run of its config and seed, with no robot declared dead."""
    import rclpy

    from ei_coordination.config import TrialConfig
    from ei_msgs_py import codecs, topics
    from ei_msgs_py.qos import COMMAND, STREAM, TELEMETRY, to_rclpy
    from ei_msgs_py.records import Command, ConflictEvent, Method
    from ei_sim.ros.graph import InProcessRun
    from ei_sim.world.runner import build, run_trial

    for k in range(cases):
        seed = rng.randrange(1000)
        cfg = TrialConfig(robots=3, selector=rng.choice(["ei", "repel", "rnd"]),
                          duration_s=rng.choice([2.0, 4.0])).validate()
        t0 = time.monotonic()
        problem = None
        err = ""
        try:
            with InProcessRun(cfg, seed) as run:
                node = rclpy.create_node(f"stranger_{k}", context=run.context)
                twist_t = topics.message_class(topics.TWIST_TYPE)
                arr_t = topics.message_class(topics.ARRAY_TYPE)
                pubs = {
                    "command": [node.create_publisher(twist_t, topics.command(i), to_rclpy(COMMAND))
                                for i in range(cfg.robots)],
                    "telemetry": [node.create_publisher(arr_t, topics.telemetry(i), to_rclpy(TELEMETRY))
                                  for i in range(cfg.robots)],
                    "observation": [node.create_publisher(arr_t, topics.observation(i), to_rclpy(STREAM))
                                    for i in range(cfg.robots)],
                }
                world, sensors, *_ = build(cfg, seed)
                period = codecs.dt_ns(cfg.world.dt)
                event = ConflictEvent(robot=0, index=0, method=Method.NOISE, other=1, start_tick=0,
                                      active_end_tick=1, next_start_tick=2, fuel=0.0, c=0.0,
                                      dt=0.1, ei=0.5, reward=-0.5)
                other_token = (run.run_token + 1 + rng.randrange(1000)) % codecs.MAX_RUN_TOKEN

                def attack():
                    i = rng.randrange(cfg.robots)
                    tick = run.sim.tick
                    kind = rng.choice(["command", "telemetry", "observation"])
                    if kind == "command":
                        good = codecs.encode_command(Command.zeros(1), 0, tick * period,
                                                     topics.robot_frame(i), other_token)
                    elif kind == "telemetry":
                        good = codecs.encode_telemetry(i, tick, [event], total=1, selector="ei",
                                                       token=other_token)
                    else:
                        obs = sensors.observe(world)
                        obs.tick = tick
                        good = codecs.encode_observations(obs, rows=[i], token=other_token)[0]
                    msg = good if rng.random() < 0.3 else _random_message(rng, good)
                    pubs[kind][i].publish(msg)

                node.create_timer(0.005, attack)
                run.executor.add_node(node)
                try:
                    finished = run.run(timeout=CASE_SECONDS)
                finally:
                    run.executor.remove_node(node)
                    node.destroy_node()
                if not finished:
                    problem = f"the run did not end ({run.sim.error or run.sim.state})"
                elif run.sim.summary != run_trial(cfg, seed).summary:
                    problem = "the result differs from the headless run"
                elif run.sim.dead:
                    problem = f"robots declared dead: {sorted(run.sim.dead)}"
        except Exception:  # noqa: BLE001  (what the fuzzer looks for)
            import traceback

            err = traceback.format_exc()
            problem = "traceback"
        secs = time.monotonic() - t0
        tally.tried += 1
        if problem is None and secs > 2 * CASE_SECONDS:
            problem = f"took {secs:.1f} s"
        if problem is None:
            tally.ok += 1
        else:
            tally.failures.append(f"graph case {k} ({cfg.selector}, seed {seed}): {problem}: {err[-300:]}")


def make_bag(workdir: Path, compression: str = "none") -> tuple[Path, int]:
    """A small bag of a headless trial (the tests' bag maker), its chunks compressed with
    ``compression`` (none, zstd: the recorder's)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from support import bagmaker

    cfg = bagmaker.small_config(robots=3, duration_s=10.0, selector="ei", cost="known")
    path = workdir / f"fuzz_base_{compression}.mcap"
    summary = bagmaker.make_bag(path, cfg, seed=1, compression=compression)
    return path, int(summary["pucks_delivered"])


def run(cases: int, seed: int, only: set[str] | None = None) -> dict[str, Tally]:
    rng = random.Random(seed)
    tallies: dict[str, Tally] = {}
    with tempfile.TemporaryDirectory(prefix="ei_fuzz_") as tmp:
        work = Path(tmp)
        if only is None or "config" in only:
            fuzz_configs(rng, cases, tallies.setdefault("config", Tally()))
        if only is None or "bag" in only:
            bag, delivered = make_bag(work)
            zbag, _ = make_bag(work, "zstd")
            fuzz_bags(rng, cases, tallies.setdefault("bag", Tally()), bag, delivered, work, zbag)
        if only is None or "game" in only:
            fuzz_games(rng, cases, tallies.setdefault("game", Tally()), work)
        if only is None or "replay" in only:
            bag, _ = make_bag(work)
            fuzz_replays(rng, cases, tallies.setdefault("replay", Tally()), bag, work)
        if only is None or "graph" in only:
            fuzz_graph(rng, max(1, cases // 10), tallies.setdefault("graph", Tally()))
    return tallies


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=100, help="cases per category (default 100)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--only", default="",
                    help="comma-separated categories: config,bag,game,replay,graph")
    args = ap.parse_args()
    import os

    from ei_ros.dds import isolated_env, pick_domain_id, shm_cleanup

    os.environ.update(isolated_env(pick_domain_id()))  # replay and graph: a domain of our own
    for gone in ("ROS_STATIC_PEERS", "ROS_LOCALHOST_ONLY"):
        os.environ.pop(gone, None)
    import logging

    logging.disable(logging.WARNING)  # the bag reader's own truncation warnings
    only = set(args.only.split(",")) if args.only else None
    t = time.monotonic()
    with shm_cleanup():
        tallies = run(args.cases, args.seed, only)
    for name, tally in tallies.items():
        print(tally.line(name))
        for f in tally.failures[:10]:
            print("   ", f)
    print(f"fuzz: seed {args.seed}, {time.monotonic() - t:.0f} s")
    return 0 if all(not t.failures for t in tallies.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
