"""scripts/teambots_check.py, the parts that need no TeamBots: the ``.dsc`` it writes
(parsed back), the monitor's output it reads, the command of our side, the table it
prints from stored rows, and its bad input (one line, exit 2).  The check itself needs a
TeamBots source tree and a JDK: docs/teambots_check.md."""

from __future__ import annotations

import itertools
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from support.helpers import load_script

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "teambots_check.py"
tc = load_script("teambots_check")

R = 0.247


def parse_dsc(text: str) -> dict:
    """The statements of a .dsc (comments dropped; a statement may span lines)."""
    words = [w for line in text.splitlines() for w in line.split("//")[0].split()]
    out = {"robots": [], "objects": []}
    i = 0
    arity = {"bounds": 4, "seed": 1, "timestep": 1, "timeout": 1, "background": 1, "robot": 8, "object": 8}
    while i < len(words):
        kw = words[i]
        args = words[i + 1:i + 1 + arity[kw]]
        i += 1 + arity[kw]
        if kw == "robot":
            out["robots"].append({"cls": args[0], "cs": args[1], "x": float(args[2]), "y": float(args[3]),
                                  "t": float(args[4]), "vc": int(args[7])})
        elif kw == "object":
            out["objects"].append({"cls": args[0], "x": float(args[1]), "y": float(args[2]),
                                   "r": float(args[4]), "vc": int(args[7])})
        else:
            assert kw not in out, f"{kw} twice"
            out[kw] = [float(a) if kw != "background" else a for a in args]
    return out


@pytest.mark.parametrize("home,n,seed", [("corner", 3, 1), ("corner", 39, 5), ("centre", 15, 2),
                                         ("centre", 39, 4)])
def test_the_dsc_is_the_projects_world_in_teambots_frame(home, n, seed):
    d = parse_dsc(tc.write_dsc(n, home, seed))
    left, right, bottom, top = d["bounds"]
    hx, hy = {"corner": (0.6, 0.6), "centre": (2.5, 2.5)}[home]
    # forage.java's home (0, 0) is the home point: the 5 m arena's bounds round it
    assert (left, right, bottom, top) == pytest.approx((-hx, 5 - hx, -hy, 5 - hy))
    assert d["seed"] == [seed] and d["timestep"] == [100] and d["timeout"] == [1200000]
    # the monitor is the first object, of a vision class no robot looks for
    assert d["objects"][0]["cls"] == "TBCheckMonitor" and d["objects"][0]["vc"] not in (0, 2)
    pucks = d["objects"][1:]
    kinds = [p["cls"] for p in pucks]
    assert kinds.count("EDU.gatech.cc.is.simulation.AttractorSim") == 20
    assert kinds.count("EDU.gatech.cc.is.simulation.SquiggleBallSim") == 20 and len(pucks) == 40
    for p in pucks:
        assert p["r"] == pytest.approx(0.0762) and p["vc"] == 0
        assert math.hypot(p["x"], p["y"]) > 0.75  # none where forage.java would not seek it
        assert left + 0.0762 <= p["x"] <= right - 0.0762 and bottom + 0.0762 <= p["y"] <= top - 0.0762
    robots = d["robots"]
    assert len(robots) == n
    for r in robots:
        assert r["cls"] == "EDU.gatech.cc.is.abstractrobot.MultiForageN150Sim" and r["cs"] == "forage"
        assert r["vc"] == 2 and -math.pi <= r["t"] <= math.pi
        assert left + R + 0.05 - 1e-6 <= r["x"] <= right - R - 0.05 + 1e-6
        assert bottom + R + 0.05 - 1e-6 <= r["y"] <= top - R - 0.05 + 1e-6
    for a, b in itertools.combinations(robots, 2):
        assert math.hypot(a["x"] - b["x"], a["y"] - b["y"]) >= 2 * R + 0.05 - 1e-5


def test_the_dsc_is_the_seeds():
    assert tc.write_dsc(15, "corner", 3) == tc.write_dsc(15, "corner", 3)
    assert tc.write_dsc(15, "corner", 3) != tc.write_dsc(15, "corner", 4)
    a, b = parse_dsc(tc.write_dsc(15, "corner", 3)), parse_dsc(tc.write_dsc(15, "centre", 3))
    # the same draws, shifted into each home's frame (pucks too, where none is too near home)
    assert [c for r in a["robots"] for c in (r["x"] + 0.6, r["y"] + 0.6)] == \
        pytest.approx([c for r in b["robots"] for c in (r["x"] + 2.5, r["y"] + 2.5)], abs=1e-5)


def test_every_number_of_the_dsc_reads_back_in_teambots():
    # TeamBots' PreProcessor re-prints each number with Java's Double.toString: 0.000417
    # would come out as 4.17E-4, which its tokenizer cannot read (the load fails)
    assert [tc.writable(v) for v in (0.0, -0.0, 0.001, -0.001, 0.0004, -0.000417, 1e-7, 2.5)] == \
        [True, True, True, True, False, False, True, True]
    number = re.compile(r"(?<![\w.])-?\d+(?:\.\d+)?(?![\w.])")
    for n, home, seed in itertools.product((15, 39), tc.HOMES, range(1, 21)):
        text = "\n".join(ln for ln in tc.write_dsc(n, home, seed).splitlines() if not ln.startswith("//"))
        values = [float(v) for v in number.findall(text)]
        assert len(values) >= 4 + 3 + 3 * n + 3 * 40
        bad = [v for v in values if v != 0 and abs(v) < 0.001]
        assert bad == [], (n, home, seed, bad)  # (15, corner, 19) had a heading of 0.000417


def test_the_constants_are_the_project_world_defaults():
    from ei_coordination.config import RobotConfig, WorldConfig

    w = WorldConfig()
    assert (w.arena_size, w.robot_radius, w.start_clearance) == (tc.ARENA, tc.ROBOT_RADIUS, tc.START_CLEARANCE)
    assert (w.stationary_pucks, w.moving_pucks, w.puck_radius) == \
        (tc.STATIONARY_PUCKS, tc.MOVING_PUCKS, tc.PUCK_RADIUS)
    assert w.puck_home_clearance == tc.PUCK_HOME_CLEARANCE and w.puck_margin == tc.PUCK_WALL_MARGIN
    assert tuple(w.home_at) == tc.HOMES["corner"] and round(w.dt * 1000) == tc.TIMESTEP_MS
    assert w.puck_speed == 0.61  # SquiggleBallSim.MAX_TRANSLATION, which the .dsc cannot set
    assert tc.SILENT_RANGE < 2 * w.robot_radius < RobotConfig().conflict_range


def test_a_silenced_detector_detects_no_conflict_where_the_default_detects_many():
    import ei_foraging

    cmd = tc.ours_command("ei-forage", 39, "centre", 1)
    assert cmd[cmd.index("--robots") + 1] == "39" and cmd[cmd.index("--seed") + 1] == "1"
    assert "robot.conflict_range=0.01" in cmd and "world.home_at=[0.5,0.5]" in cmd
    assert "world.home_at=[0.12,0.12]" in tc.ours_command("ei-forage", 3, "corner", 1)
    base = {"robots": 39, "duration_s": 10, "world": {"home_at": [0.5, 0.5]}}
    silent = ei_foraging.run_trial({**base, "robot": {"conflict_range": tc.SILENT_RANGE}}, seed=1)
    loud = ei_foraging.run_trial(base, seed=1)
    assert silent.summary.conflicts == 0 and loud.summary.conflicts > 5


def monitor_output(p600=7, p1200=9, downs=None, outside=0, pucks=40):
    downs = [p600, p1200 - p600] if downs is None else downs
    return "\n".join(["TeamBots 2.0", f"TBCHECK start pucks={pucks} robots=5"] + ["put down"] * downs[0] +
                     [f"TBCHECK t_ms=600000 delivered={p600} outside={outside}"] + ["put down"] * downs[1] +
                     [f"TBCHECK t_ms=1200000 delivered={p1200} outside={outside}"]) + "\n"


def test_the_monitor_output_is_read_and_checked():
    assert tc.parse_monitor(monitor_output(7, 9)) == {600: 7, 1200: 9}
    with pytest.raises(tc.CheckError, match="put down"):
        tc.parse_monitor(monitor_output(7, 9, downs=[6, 2]))
    with pytest.raises(tc.CheckError, match="outside the arena"):
        tc.parse_monitor(monitor_output(outside=1))
    with pytest.raises(tc.CheckError, match="39 pucks"):
        tc.parse_monitor(monitor_output(pucks=39))
    with pytest.raises(tc.CheckError, match="did not report"):
        tc.parse_monitor("TeamBots 2.0\nerror trying to load x.dsc\n")


ROWS = """side,robots,home,seed,pucks_600,pucks_1200,wall_s
teambots,15,corner,1,4,6,9.5
ours,15,corner,1,5,8,2.25
teambots,3,centre,1,5,6,0.5
ours,3,centre,1,7,8,0.25
teambots,3,corner,1,10,20,1.0
teambots,3,corner,2,12,21,2.0
ours,3,corner,1,11,19,3.0
ours,3,corner,2,11,23,3.5
"""

TABLE = """\
| N | home | seeds | TeamBots 10 min | TeamBots 20 min | ours 10 min | ours 20 min | TeamBots wall s | ours wall s |
| ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |
| 3 | corner | 2 | 11.0 ± 1.4 | 20.5 ± 0.7 | 11.0 ± 0.0 | 21.0 ± 2.8 | 1.50 (1.00-2.00) | 3.25 (3.00-3.50) |
| 3 | centre | 1 | 5.0 | 6.0 | 7.0 | 8.0 | 0.50 (0.50-0.50) | 0.25 (0.25-0.25) |
| 15 | corner | 1 | 4.0 | 6.0 | 5.0 | 8.0 | 9.50 (9.50-9.50) | 2.25 (2.25-2.25) |
"""


def test_the_table_of_stored_rows(tmp_path, capsys):
    rows = tmp_path / "rows.csv"
    rows.write_text(ROWS)
    assert tc.main(["--from-rows", str(rows)]) == 0
    out = capsys.readouterr()
    assert out.out == TABLE and out.err == ""
    # the rows file the script writes reads back to the same rows
    again = tmp_path / "again.csv"
    tc.write_rows(again, tc.read_rows(rows))
    assert again.read_text() == ROWS


DOCS = Path(__file__).resolve().parents[1] / "docs"


def test_the_committed_rows_are_the_full_check_and_its_table_is_the_docs():
    rows = tc.read_rows(DOCS / "results" / "teambots_check" / "rows.csv")
    cells = {(r["side"], r["robots"], r["home"], r["seed"]) for r in rows}
    assert cells == set(itertools.product(tc.SIDES, tc.DEFAULT_SIZES, tc.HOMES, range(1, 6)))
    assert len(rows) == len(cells) == 2 * 6 * 2 * 5
    assert all(0 <= r["pucks_600"] <= r["pucks_1200"] <= 40 and r["wall_s"] > 0 for r in rows)
    assert "\n" + tc.table(rows) + "\n" in (DOCS / "teambots_check.md").read_text(encoding="utf-8")


def test_the_committed_20_seed_rows_are_pairs_and_their_table_is_the_docs():
    rows = tc.read_rows(DOCS / "results" / "teambots_check" / "rows_20seeds.csv")
    by_side = {s: {(r["robots"], r["home"], r["seed"]) for r in rows if r["side"] == s} for s in tc.SIDES}
    assert by_side["teambots"] == by_side["ours"] and len(rows) == 2 * len(by_side["ours"])
    assert {h for _, h, _ in by_side["ours"]} == {"corner"}
    # our side is deterministic: its seeds 1-5 are the first run's rows, to the puck
    first = {(r["robots"], r["home"], r["seed"]): (r["pucks_600"], r["pucks_1200"])
             for r in tc.read_rows(DOCS / "results" / "teambots_check" / "rows.csv") if r["side"] == "ours"}
    again = {(r["robots"], r["home"], r["seed"]): (r["pucks_600"], r["pucks_1200"])
             for r in rows if r["side"] == "ours" and r["seed"] <= 5}
    assert again and all(first[k] == v for k, v in again.items())
    assert "\n" + tc.table(rows) + "\n" in (DOCS / "teambots_check.md").read_text(encoding="utf-8")


def run_script(*args, env=None, cwd=None):
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True,
                          env=env, cwd=cwd, timeout=60)


def fake_tree(root: Path) -> Path:
    for f in tc.TREE_FILES:
        (root / f).parent.mkdir(parents=True, exist_ok=True)
        (root / f).write_text("// not really TeamBots\n")
    return root


@pytest.mark.parametrize("args,says", [
    ((), "--teambots DIR is required"),
    (("--teambots", "/nonexistent/teambots"), "no such directory"),
    (("--teambots", "."), "not a TeamBots 2.0 source tree"),
    (("--teambots", ".", "--sizes", "3,x"), "--sizes"),
    (("--teambots", ".", "--sizes", "0"), "--sizes"),
    (("--teambots", ".", "--homes", "moon"), "--homes"),
    (("--teambots", ".", "--seeds", "0"), "--seeds"),
    (("--teambots", ".", "--bogus"), "unrecognized arguments"),
    (("--from-rows", "/nonexistent/rows.csv"), "No such file"),
    (("--from-rows", "bad.csv"), "not a rows file"),
    (("--from-rows", "badrow.csv"), "badrow.csv:3"),
    (("--from-rows", "rows.csv", "--teambots", "."), "runs nothing"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, says):
    (tmp_path / "bad.csv").write_text("a,b\n1,2\n")
    (tmp_path / "badrow.csv").write_text(ROWS.splitlines()[0] + "\nours,3,corner,1,1,2,0.5\nours,3,corner,x,1,2,0.5\n")
    (tmp_path / "rows.csv").write_text(ROWS)
    res = run_script(*args, cwd=tmp_path)
    assert res.returncode == 2, res
    assert res.stdout == "" and len(res.stderr.splitlines()) == 1 and says in res.stderr, res.stderr
    assert res.stderr.startswith("teambots_check: ")


def test_no_javac_is_one_line_and_exit_2(tmp_path):
    tree = fake_tree(tmp_path / "tb")
    tc.check_tree(tree)  # a tree with TeamBots' files passes the check
    env = {**os.environ, "PATH": str(tmp_path / "empty")}
    res = run_script("--teambots", str(tree), "--ei-forage", sys.executable, env=env)
    assert res.returncode == 2 and len(res.stderr.splitlines()) == 1, res
    assert "no javac on PATH" in res.stderr
