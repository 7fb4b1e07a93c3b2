#!/usr/bin/env python3
"""The world against TeamBots itself: the same arena, pucks and home in TeamBots 2.0 and
in the project's world, both steered by TeamBots' forage control system alone.

    .venv/bin/python scripts/teambots_check.py --teambots /tmp/teambots --out rows.csv
    .venv/bin/python scripts/teambots_check.py --from-rows docs/results/teambots_check/rows.csv

``--teambots DIR`` is a TeamBots 2.0 source tree the user provides (it is not shipped
here; docs/teambots_check.md says where to get one).  The script compiles, with javac,
the tree's headless simulator ``TBSim.TBSimNoGraphics``, the robot and puck classes and
the stock forage demo ``Domains/Forage/forage.java`` into a build directory, together
with one small class of its own, ``TBCheckMonitor`` (below, compiled against the tree).
For every group size N, home placement and seed it writes a ``.dsc`` of the project's
world (a 5 m x 5 m walled arena, 20 stationary and 20 moving pucks of radius 0.0762 m,
N robots at random non-overlapping start poses, the home at the corner, the project's
default, or at the centre, as TeamBots' forage.dsc has it) and runs

* TeamBots: ``java TBSim.TBSimNoGraphics trial.dsc``, the monitor printing how many pucks
  have been delivered after 600 and 1200 simulated seconds, then ending the run;
* ours: ``ei-forage sim --robots N --seed S --duration 1200 --json`` with the conflict
  detector silenced (``robot.conflict_range`` far below 2R, the closest two robot
  centres can come, so no conflict is ever detected and only the forage control system
  steers; every trial's summary must say 0 conflicts) and the same home.

Each process's wall time is measured around it, start-up included.  The rows (one per
side and trial) go to ``--out``; the table (pucks at 10 and 20 minutes, mean +- sd over the
seeds, and each side's wall seconds a trial) is printed on stdout.  ``--from-rows`` prints
the table of stored rows and runs nothing.

Where the home is: forage.java's home is the fixed point (0, 0) of TeamBots' frame, so
the ``.dsc`` puts the arena's bounds round it (``bounds -0.6 4.4 -0.6 4.4`` for the corner
home at 0.12 x 5 m, ``bounds -2.5 2.5 -2.5 2.5`` for the centre): the demo's code is
compiled as it is.  The walls: TeamBots' objects learn the arena's bounds only when they
are drawn (``SimpleN150Sim.draw`` and ``AttractorSim.draw`` set them), which the headless
simulator never does, so headless TeamBots has no walls (robots bounded at +-1000 m,
pucks at +-10 m).  The monitor, the first object of the ``.dsc``, draws every object once
into an off-screen image before the first move, exactly as the graphical simulator draws
them each frame, which hands them the bounds.

Bad input (flags, a missing directory, no javac, a tree that is not TeamBots, a rows
file that is not this script's) is one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import random
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

PROG = "teambots_check"

# -- the project's world (the defaults of ei_coordination.config.WorldConfig; the test
# suite checks that they still are) and TeamBots' classes for it -----------------------
ARENA = 5.0  # m, square, walled
ROBOT_RADIUS = 0.247  # SimpleN150.RADIUS
START_CLEARANCE = 0.05  # m between robots and from the walls at the start
STATIONARY_PUCKS = 20
MOVING_PUCKS = 20
PUCK_RADIUS = 0.0762
PUCK_WALL_MARGIN = PUCK_RADIUS + 0.05  # how far from a wall a puck's centre starts
PUCK_HOME_CLEARANCE = 0.75  # no puck starts this close to home (forage.java never seeks one there)
HOMES = {"corner": (0.12, 0.12), "centre": (0.5, 0.5)}  # world.home_at, fractions of the side
DEFAULT_SIZES = (3, 5, 15, 25, 35, 39)
DURATION_S = 1200
MARKS_S = (600, 1200)
TIMESTEP_MS = 100  # forage.dsc's timestep; the project's world.dt
SILENT_RANGE = 0.01  # robot.conflict_range (m): far below 2R = 0.494, so no conflict is detected
TEAMBOTS_TIMEOUT_S = 900  # a TeamBots run that failed to load its .dsc never ends by itself

ROBOT_CLASS = "EDU.gatech.cc.is.abstractrobot.MultiForageN150Sim"
STATIONARY_CLASS = "EDU.gatech.cc.is.simulation.AttractorSim"
MOVING_CLASS = "EDU.gatech.cc.is.simulation.SquiggleBallSim"
MONITOR_CLASS = "TBCheckMonitor"
CONTROL_SYSTEM = "forage"
ROBOT_VISION_CLASS = 2  # forage.dsc's robots
PUCK_VISION_CLASS = 0  # forage.java's va_VisualObjects_r(0, ...)
MONITOR_VISION_CLASS = 9  # a class nothing looks for

#: files a TeamBots 2.0 tree has (relative to its root)
TREE_FILES = ("src/TBSim/TBSimNoGraphics.java", "src/TBSim/SimulationCanvas.java",
              "src/EDU/gatech/cc/is/clay/v_Avoid_va.java",
              "src/EDU/gatech/cc/is/abstractrobot/MultiForageN150Sim.java",
              "src/EDU/gatech/cc/is/simulation/AttractorSim.java",
              "src/EDU/gatech/cc/is/simulation/SquiggleBallSim.java",
              "Domains/Forage/forage.java")

ROW_FIELDS = ("side", "robots", "home", "seed", "pucks_600", "pucks_1200", "wall_s")
SIDES = ("teambots", "ours")

MONITOR_JAVA = r"""
// The teambots_check monitor (the EI foraging project's scripts/teambots_check.py; not
// part of TeamBots).  The first object of the .dsc: at its first step, before any object
// has moved, it draws every object into an off-screen image, as TBSim's graphical
// SimulationCanvas does every frame, which hands each object the arena's bounds
// (-Dtbcheck.bounds=left,right,bottom,top).  At each mark (-Dtbcheck.marks, simulated
// ms) it prints how many pucks have been put down (AttractorSim.putDown makes a puck
// invisible, vision class -1) and how many robots' centres are outside the bounds;
// after the last mark it ends the run.
import java.awt.Color;
import java.awt.Graphics;
import java.awt.image.BufferedImage;
import EDU.gatech.cc.is.util.Vec2;
import EDU.gatech.cc.is.simulation.SimulatedObject;
import EDU.gatech.cc.is.simulation.AttractorSim;
import EDU.gatech.cc.is.abstractrobot.Simple;
import EDU.gatech.cc.is.communication.Message;
import EDU.cmu.cs.coral.util.Polygon2;
import EDU.cmu.cs.coral.util.Circle2;

public class TBCheckMonitor implements SimulatedObject
	{
	private Vec2 position = new Vec2(0, 0);
	private int visionclass = -1, id = 0;
	private long elapsed = 0;
	private boolean bounded = false;
	private long[] marks;
	private int next = 0;
	private double left, right, bottom, top;

	public void init(double x, double y, double t, double r, Color f, Color b,
		int v, int i, long s)
		{
		position = new Vec2(x, y);
		visionclass = v;
		id = i;
		String[] bs = System.getProperty("tbcheck.bounds").split(",");
		left = Double.parseDouble(bs[0]); right = Double.parseDouble(bs[1]);
		bottom = Double.parseDouble(bs[2]); top = Double.parseDouble(bs[3]);
		String[] ms = System.getProperty("tbcheck.marks").split(",");
		marks = new long[ms.length];
		for (int k = 0; k < ms.length; k++) marks[k] = Long.parseLong(ms[k]);
		}

	public void takeStep(long dt, SimulatedObject[] all)
		{
		if (!bounded)
			{
			bounded = true;
			int w = 500, h = 500, pucks = 0, robots = 0;
			Graphics g = new BufferedImage(w, h, BufferedImage.TYPE_INT_RGB).getGraphics();
			for (int k = 0; k < all.length; k++)
				{
				if (all[k] != this) all[k].draw(g, w, h, top, bottom, left, right);
				if (all[k] instanceof AttractorSim) pucks++;
				if (all[k] instanceof Simple) robots++;
				}
			System.out.println("TBCHECK start pucks=" + pucks + " robots=" + robots);
			}
		// the objects after this one have stepped `elapsed / dt` times
		while (next < marks.length && elapsed >= marks[next])
			{
			int delivered = 0, outside = 0;
			for (int k = 0; k < all.length; k++)
				{
				if ((all[k] instanceof AttractorSim) && all[k].getVisionClass() == -1)
					delivered++;
				Vec2 p = all[k].getPosition();
				if ((all[k] instanceof Simple)
					&& (p.x < left || p.x > right || p.y < bottom || p.y > top))
					outside++;
				}
			System.out.println("TBCHECK t_ms=" + marks[next] + " delivered=" + delivered
				+ " outside=" + outside);
			next++;
			}
		if (next >= marks.length)
			{
			System.out.flush();
			System.exit(0);
			}
		elapsed += dt;
		}

	public boolean isObstacle() { return false; }
	public boolean isPushable() { return false; }
	public boolean isPickupable() { return false; }
	public Vec2 getClosestPoint(Vec2 from) { return new Vec2(99999999, 0); }
	public boolean checkCollision(Circle2 c) { return false; }
	public boolean checkCollision(Polygon2 p) { return false; }
	public Vec2 getPosition() { return new Vec2(position.x, position.y); }
	public Vec2 getCenter(Vec2 from) { return new Vec2(99999999, 0); }
	public void push(Vec2 d, Vec2 v) { }
	public void pickUp(SimulatedObject o) { }
	public void putDown(Vec2 p) { }
	public void setVisionClass(int v) { visionclass = v; }
	public int getVisionClass() { return visionclass; }
	public int getID() { return id; }
	public void setID(int i) { id = i; }
	public void receive(Message m) { }
	public void quit() { }
	public void draw(Graphics g, int w, int h, double t, double b, double l, double r) { }
	public void drawIcon(Graphics g, int w, int h, double t, double b, double l, double r) { }
	public void drawID(Graphics g, int w, int h, double t, double b, double l, double r) { }
	public void drawTrail(Graphics g, int w, int h, double t, double b, double l, double r) { }
	public void setTrailLength(int l) { }
	public void clearTrail() { }
	public void drawState(Graphics g, int w, int h, double t, double b, double l, double r) { }
	public void draw(Vec2 p, Graphics g, int w, int h, double t, double b, double l, double r) { }
	}
"""


class CheckError(Exception):
    """Bad input or a failed run: one line on stderr, exit status 2."""


# -- the world -------------------------------------------------------------------------
def writable(v: float) -> bool:
    """Whether TeamBots reads ``v`` back as written.  Its PreProcessor re-prints every
    number of a .dsc with Java's Double.toString, which writes 0 < |v| < 0.001 as
    ``4.17E-4``; the simulator's tokenizer then reads ``4.17`` and a word ``E-4``, and
    the load fails.  So no such value is written: a draw that would need one is redrawn."""
    r = round(v, 6)
    return r == 0 or abs(r) >= 0.001


def home_point(home: str) -> tuple[float, float]:
    fx, fy = HOMES[home]
    return ARENA * fx, ARENA * fy


def start_poses(n: int, home: tuple[float, float], rng: random.Random) -> list[tuple[float, float, float]]:
    """N robots uniform in the arena, R + clearance from the walls and 2R + clearance
    apart (centre to centre), headings uniform: the project's placement rule (and each
    value :func:`writable` in TeamBots' frame, whose origin is ``home``)."""
    lo = ROBOT_RADIUS + START_CLEARANCE
    hi = ARENA - lo
    min_d = 2 * ROBOT_RADIUS + START_CLEARANCE
    placed: list[tuple[float, float]] = []
    for _ in range(n):
        for _attempt in range(5000):
            p = (rng.uniform(lo, hi), rng.uniform(lo, hi))
            if writable(p[0] - home[0]) and writable(p[1] - home[1]) and \
                    all(math.hypot(p[0] - q[0], p[1] - q[1]) >= min_d for q in placed):
                placed.append(p)
                break
        else:
            raise CheckError(f"could not place {n} robots without overlap in the {ARENA:g} m arena")
    out = []
    for x, y in placed:
        th = rng.uniform(-math.pi, math.pi)
        while not writable(th):
            th = rng.uniform(-math.pi, math.pi)
        out.append((x, y, th))
    return out


def puck_positions(m: int, home: tuple[float, float], rng: random.Random) -> list[tuple[float, float]]:
    """M pucks uniform in the arena, off the walls, more than 0.75 m from home (each
    value :func:`writable` in TeamBots' frame)."""
    lo, hi = PUCK_WALL_MARGIN, ARENA - PUCK_WALL_MARGIN
    out: list[tuple[float, float]] = []
    while len(out) < m:
        p = (rng.uniform(lo, hi), rng.uniform(lo, hi))
        if math.hypot(p[0] - home[0], p[1] - home[1]) > PUCK_HOME_CLEARANCE and \
                writable(p[0] - home[0]) and writable(p[1] - home[1]):
            out.append(p)
    return out


def bounds(home: str) -> tuple[float, float, float, float]:
    """The arena in TeamBots' frame, whose origin is forage.java's home: left, right,
    bottom, top."""
    hx, hy = home_point(home)
    return -hx, ARENA - hx, -hy, ARENA - hy


def _num(v: float) -> str:
    return f"{v:.6f}".rstrip("0").rstrip(".") if v != 0 else "0"


def write_dsc(n: int, home: str, seed: int) -> str:
    """The ``.dsc`` of one trial: the project's arena, pucks and home, N robots running
    the stock forage control system, the seed; positions in TeamBots' frame (the home at
    the origin).  The start poses are drawn from ``random.Random(seed)``."""
    rng = random.Random(seed)
    hx, hy = home_point(home)
    poses = start_poses(n, (hx, hy), rng)
    pucks = puck_positions(STATIONARY_PUCKS + MOVING_PUCKS, (hx, hy), rng)
    l, r, b, t = bounds(home)
    lines = [
        f"// teambots_check: {n} robots, home at the {home} "
        f"({_num(hx)}, {_num(hy)}) m of the {_num(ARENA)} m arena, seed {seed}",
        "// written by the EI foraging project's scripts/teambots_check.py; TeamBots' frame",
        "// has forage.java's home (0, 0) at the home point",
        f"bounds {_num(l)} {_num(r)} {_num(b)} {_num(t)}",
        f"seed {seed}",
        f"timestep {TIMESTEP_MS}",
        f"timeout {DURATION_S * 1000}",
        "background xFFFFFF",
        f"object {MONITOR_CLASS} 0 0 0 0 x000000 x000000 {MONITOR_VISION_CLASS}",
    ]
    for x, y, th in poses:
        lines.append(f"robot {ROBOT_CLASS} {CONTROL_SYSTEM} {_num(x - hx)} {_num(y - hy)} {_num(th)} "
                     f"x000000 xFF0000 {ROBOT_VISION_CLASS}")
    for k, (x, y) in enumerate(pucks):
        cls, colour = (STATIONARY_CLASS, "x0000FF") if k < STATIONARY_PUCKS else (MOVING_CLASS, "xFFA000")
        lines.append(f"object {cls} {_num(x - hx)} {_num(y - hy)} 0 {_num(PUCK_RADIUS)} "
                     f"{colour} x000000 {PUCK_VISION_CLASS}")
    return "\n".join(lines) + "\n"


# -- TeamBots ---------------------------------------------------------------------------
def check_tree(tree: Path) -> None:
    if not tree.is_dir():
        raise CheckError(f"--teambots {tree}: no such directory")
    missing = [f for f in TREE_FILES if not (tree / f).is_file()]
    if missing:
        raise CheckError(f"--teambots {tree}: not a TeamBots 2.0 source tree (no {missing[0]})")


def check_jdk() -> None:
    for tool in ("javac", "java"):
        if shutil.which(tool) is None:
            raise CheckError(f"no {tool} on PATH (a JDK is needed to build TeamBots)")


def build_teambots(tree: Path, build: Path) -> None:
    """Compile the headless simulator, the forage demo, the robot and puck classes (and
    what they use, through -sourcepath) and the monitor into ``build``."""
    check_jdk()
    build.mkdir(parents=True, exist_ok=True)
    harness = build / "harness"
    harness.mkdir(exist_ok=True)
    (harness / f"{MONITOR_CLASS}.java").write_text(MONITOR_JAVA, encoding="utf-8")
    sources = [tree / "src/TBSim/TBSimNoGraphics.java", tree / "Domains/Forage/forage.java",
               tree / "src/EDU/gatech/cc/is/abstractrobot/MultiForageN150Sim.java",
               tree / "src/EDU/gatech/cc/is/simulation/AttractorSim.java",
               tree / "src/EDU/gatech/cc/is/simulation/SquiggleBallSim.java",
               harness / f"{MONITOR_CLASS}.java"]
    # -cp is the build dir alone: the tree's own stale .class files are never used
    cmd = ["javac", "-nowarn", "-encoding", "ISO-8859-1", "-cp", str(build),
           "-sourcepath", str(tree / "src"), "-d", str(build)] + [str(s) for s in sources]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        first = next((ln for ln in (res.stderr + res.stdout).splitlines() if "error" in ln),
                     "(no message)")
        raise CheckError(f"javac failed on {tree}: {first.strip()}")


def parse_monitor(out: str) -> dict[int, int]:
    """``{mark_s: delivered}`` from a TeamBots run's stdout; each count is checked
    against the "put down" lines AttractorSim printed before it."""
    got: dict[int, int] = {}
    put_downs = 0
    started = False
    for line in out.splitlines():
        if line.strip() == "put down":
            put_downs += 1
        elif line.startswith("TBCHECK start"):
            started = True
            kv = dict(f.split("=") for f in line.split()[2:])
            if int(kv["pucks"]) != STATIONARY_PUCKS + MOVING_PUCKS:
                raise CheckError(f"TeamBots loaded {kv['pucks']} pucks, not {STATIONARY_PUCKS + MOVING_PUCKS}")
        elif line.startswith("TBCHECK t_ms="):
            kv = dict(f.split("=") for f in line.split()[1:])
            mark, delivered = int(kv["t_ms"]) // 1000, int(kv["delivered"])
            if delivered != put_downs:
                raise CheckError(f"TeamBots: {delivered} pucks delivered at {mark} s but "
                                 f"{put_downs} put down")
            if int(kv["outside"]) != 0:
                raise CheckError(f"TeamBots: {kv['outside']} robots outside the arena at {mark} s "
                                 "(its objects were not given the bounds)")
            got[mark] = delivered
    if not started or set(got) != set(MARKS_S):
        tail = out.strip().splitlines()[-1:] or ["(no output)"]
        raise CheckError(f"TeamBots' run did not report its deliveries: {tail[0][:200]}")
    return got


def run_teambots(build: Path, work: Path, n: int, home: str, seed: int) -> dict:
    dsc = work / f"tb_{n}_{home}_{seed}.dsc"
    dsc.write_text(write_dsc(n, home, seed), encoding="ascii")
    l, r, b, t = bounds(home)
    cmd = ["java", "-Djava.awt.headless=true", f"-Dtbcheck.bounds={l!r},{r!r},{b!r},{t!r}",
           "-Dtbcheck.marks=" + ",".join(str(m * 1000) for m in MARKS_S),
           "-cp", str(build), "TBSim.TBSimNoGraphics", str(dsc)]
    t0 = time.perf_counter()
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=TEAMBOTS_TIMEOUT_S)
    except subprocess.TimeoutExpired as e:
        said = [ln for ln in _text(e.stdout).splitlines() + _text(e.stderr).splitlines()
                if ln.strip() not in ("put down", "picked up")]
        raise CheckError(f"TeamBots did not end within {TEAMBOTS_TIMEOUT_S} s on {dsc.name} "
                         f"(its last words: {(said or ['none'])[-1][:160]})") from None
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        raise CheckError(f"TeamBots failed (exit {res.returncode}) on {dsc.name}: "
                         f"{(res.stderr.strip().splitlines() or ['?'])[-1][:200]}")
    got = parse_monitor(res.stdout)
    return _row("teambots", n, home, seed, got[600], got[1200], wall)


def _text(b) -> str:
    return b.decode("utf-8", "replace") if isinstance(b, bytes) else (b or "")


# -- ours --------------------------------------------------------------------------------
def ours_command(ei_forage: str, n: int, home: str, seed: int) -> list[str]:
    fx, fy = HOMES[home]
    return [ei_forage, "sim", "--robots", str(n), "--seed", str(seed), "--duration", str(DURATION_S),
            "--json", "--no-progress", "--set", f"robot.conflict_range={SILENT_RANGE}",
            "--set", f"world.home_at=[{fx},{fy}]"]


def run_ours(ei_forage: str, n: int, home: str, seed: int) -> dict:
    cmd = ours_command(ei_forage, n, home, seed)
    t0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        raise CheckError(f"ei-forage sim failed (exit {res.returncode}): "
                         f"{(res.stderr.strip().splitlines() or ['?'])[-1][:200]}")
    s = json.loads(res.stdout)
    if s["conflicts"] != 0:
        raise CheckError(f"the detector was not silent: {s['conflicts']} conflicts "
                         f"({n} robots, {home}, seed {seed})")
    at = s["delivered_at"]
    return _row("ours", n, home, seed, at["600"], at["1200"], wall)


def _row(side, n, home, seed, p600, p1200, wall) -> dict:
    return {"side": side, "robots": n, "home": home, "seed": seed, "pucks_600": int(p600),
            "pucks_1200": int(p1200), "wall_s": round(wall, 3)}


def find_ei_forage(given: str | None) -> str:
    cands = [given] if given else [str(Path(sys.executable).with_name("ei-forage")), shutil.which("ei-forage")]
    for c in cands:
        if c and Path(c).is_file() and os.access(c, os.X_OK):
            return c
    raise CheckError(f"no ei-forage command{f' at {given}' if given else ''} (make .venv/.installed; "
                     "or --ei-forage PATH)")


# -- rows and the table ------------------------------------------------------------------
def write_rows(path: Path, rows: list[dict]) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=ROW_FIELDS, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    tmp.replace(path)


def read_rows(path: Path) -> list[dict]:
    try:
        with path.open(newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            if tuple(reader.fieldnames or ()) != ROW_FIELDS:
                raise CheckError(f"{path}: not a rows file of {PROG} (columns {','.join(ROW_FIELDS)})")
            rows = []
            for k, r in enumerate(reader, start=2):
                try:
                    row = _row(r["side"], int(r["robots"]), r["home"], int(r["seed"]),
                               int(r["pucks_600"]), int(r["pucks_1200"]), float(r["wall_s"]))
                except (TypeError, ValueError):
                    raise CheckError(f"{path}:{k}: a row with a missing or non-numeric value") from None
                if row["side"] not in SIDES or row["home"] not in HOMES:
                    raise CheckError(f"{path}:{k}: unknown side or home "
                                     f"({row['side'][:20]!r}, {row['home'][:20]!r})")
                rows.append(row)
    except OSError as e:
        raise CheckError(f"{path}: {e.strerror or e}") from None
    except (UnicodeDecodeError, csv.Error) as e:
        raise CheckError(f"{path}: not a CSV rows file ({e})") from None
    if not rows:
        raise CheckError(f"{path}: no rows")
    return rows


def _mean_sd(xs: list[float]) -> str:
    if not xs:
        return "-"
    m = statistics.fmean(xs)
    return f"{m:.1f} ± {statistics.stdev(xs):.1f}" if len(xs) > 1 else f"{m:.1f}"


def _wall(xs: list[float]) -> str:
    if not xs:
        return "-"
    return f"{statistics.fmean(xs):.2f} ({min(xs):.2f}-{max(xs):.2f})"


def table(rows: list[dict]) -> str:
    """The markdown table: a line per group size and home (sizes ascending, the corner
    first), each side's pucks at 10 and 20 minutes as mean ± sd over its seeds, and its
    wall seconds a trial as mean (min-max)."""
    cells = sorted({(r["robots"], r["home"]) for r in rows},
                   key=lambda c: (c[0], list(HOMES).index(c[1])))
    out = ["| N | home | seeds | TeamBots 10 min | TeamBots 20 min | ours 10 min | ours 20 min "
           "| TeamBots wall s | ours wall s |",
           "| ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for n, home in cells:
        side = {s: [r for r in rows if (r["robots"], r["home"], r["side"]) == (n, home, s)] for s in SIDES}
        seeds = sorted({r["seed"] for s in SIDES for r in side[s]})
        col = {(s, f): [r[f] for r in side[s]] for s in SIDES for f in ("pucks_600", "pucks_1200", "wall_s")}
        out.append(f"| {n} | {home} | {len(seeds)} | {_mean_sd(col['teambots', 'pucks_600'])} "
                   f"| {_mean_sd(col['teambots', 'pucks_1200'])} | {_mean_sd(col['ours', 'pucks_600'])} "
                   f"| {_mean_sd(col['ours', 'pucks_1200'])} | {_wall(col['teambots', 'wall_s'])} "
                   f"| {_wall(col['ours', 'wall_s'])} |")
    return "\n".join(out)


# -- the command line ----------------------------------------------------------------------
class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2 (argparse's own prints the usage too)
        raise CheckError(message)


def _int_list(text: str) -> list[int]:
    try:
        vals = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a comma-separated list of integers: {text[:40]!r}") from None
    if not vals or any(v < 1 for v in vals):
        raise argparse.ArgumentTypeError(f"expected positive integers, got {text[:40]!r}")
    return vals


def _homes(text: str) -> list[str]:
    vals = [v.strip() for v in text.split(",") if v.strip()]
    bad = [v for v in vals if v not in HOMES]
    if not vals or bad:
        raise argparse.ArgumentTypeError(f"homes are {','.join(HOMES)}, got {text[:40]!r}")
    return vals


def _positive(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        v = 0
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text[:40]!r}")
    return v


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = _Parser(prog=PROG, description=__doc__.split("\n\n")[0],
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--teambots", type=Path, metavar="DIR", help="a TeamBots 2.0 source tree (required to run)")
    p.add_argument("--build", type=Path, metavar="DIR",
                   help="where to compile TeamBots (default: a temporary directory, removed)")
    p.add_argument("--sizes", type=_int_list, default=list(DEFAULT_SIZES), metavar="N,N,...",
                   help="group sizes (default 3,5,15,25,35,39)")
    p.add_argument("--seeds", type=_positive, default=5, metavar="K", help="seeds 1..K a point (default 5)")
    p.add_argument("--homes", type=_homes, default=list(HOMES), metavar="H,H",
                   help="home placements: corner (the project's default), centre (forage.dsc's)")
    p.add_argument("--jobs", type=_positive, default=1,
                   help="trials at once (default 1; more than 1 makes the wall times worse measures)")
    p.add_argument("--out", type=Path, metavar="CSV", help="write the rows here (after every trial)")
    p.add_argument("--from-rows", type=Path, metavar="CSV", help="print the table of stored rows; run nothing")
    p.add_argument("--ei-forage", metavar="PATH", help="the ei-forage command (default: beside this python)")
    args = p.parse_args(argv)
    if args.from_rows is None and args.teambots is None:
        raise CheckError("--teambots DIR is required (or --from-rows CSV)")
    if args.from_rows is not None and args.teambots is not None:
        raise CheckError("--from-rows runs nothing: give it without --teambots")
    return args


def run_all(args: argparse.Namespace) -> list[dict]:
    check_tree(args.teambots)
    check_jdk()
    ei_forage = find_ei_forage(args.ei_forage)
    if args.out is not None and not args.out.parent.is_dir():
        raise CheckError(f"--out {args.out}: no such directory {args.out.parent}")
    with tempfile.TemporaryDirectory(prefix="teambots_check_") as tmp:
        build = args.build or Path(tmp) / "build"
        print(f"{PROG}: compiling TeamBots from {args.teambots} into {build} ...", file=sys.stderr)
        build_teambots(args.teambots, build)
        # the first run after an install compiles the project's numba kernels: not timed
        print(f"{PROG}: warming up ei-forage (its kernel cache) ...", file=sys.stderr)
        run_ours(ei_forage, 3, "corner", 0)
        trials = [(n, h, s) for n in args.sizes for h in args.homes for s in range(1, args.seeds + 1)]
        for n in args.sizes:  # fail fast on a size that does not fit
            start_poses(n, home_point("corner"), random.Random(0))
        rows: list[dict] = []

        def one(trial):
            n, h, s = trial
            return [run_teambots(build, Path(tmp), n, h, s), run_ours(ei_forage, n, h, s)]

        pool = ThreadPoolExecutor(max_workers=args.jobs)
        try:
            for k, pair in enumerate(pool.map(one, trials), start=1):
                rows.extend(pair)
                tb, ours = pair
                print(f"{PROG}: [{k}/{len(trials)}] N={tb['robots']} {tb['home']} seed {tb['seed']}: "
                      f"TeamBots {tb['pucks_600']}/{tb['pucks_1200']} in {tb['wall_s']:.2f} s, "
                      f"ours {ours['pucks_600']}/{ours['pucks_1200']} in {ours['wall_s']:.2f} s",
                      file=sys.stderr)
                if args.out is not None:
                    write_rows(args.out, rows)
        finally:  # on a failure the trials not yet started are dropped
            pool.shutdown(wait=True, cancel_futures=True)
    return rows


def main(argv: list[str] | None = None) -> int:
    try:
        args = parse_args(argv)
        rows = read_rows(args.from_rows) if args.from_rows is not None else run_all(args)
    except CheckError as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
