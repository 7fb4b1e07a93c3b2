"""``ei-forage report``: the summary recomputed from a bag equals the run's, every picture
is written, and damaged input is reported, never a traceback.

The main bag is recorded by the project's own recorder (``ei-forage launch --record``,
:func:`support.bagmaker.recorded_bag`), and its run's ``--json`` summary is the reference.  The
headless bags of :func:`support.bagmaker.make_bag` stand in where a test needs a bag it controls
(a second configuration, damage).  Reports run in-process through ``ei_sim.cli.main.main``
(no ROS needed: that is the point), plus one subprocess to see the real stderr.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

sys.path.insert(0, str(Path(__file__).parent))
from support import bagmaker  # noqa: E402

from ei_msgs_py.bag import BagWriter, open_bag, qos_profiles_yaml  # noqa: E402
from ei_msgs_py.bag.errors import BagError  # noqa: E402
from ei_sim.bags.summary import read_run, recompute_summary  # noqa: E402
from ei_sim.cli.main import main  # noqa: E402
from ei_sim.world.runner import run_trial  # noqa: E402

PICTURES = ("deliveries.png", "methods.png", "ei_q.png", "method_share.png", "fuel.png")


@pytest.fixture(scope="module")
def recorded() -> tuple[Path, dict]:
    return bagmaker.recorded_bag()


@pytest.fixture(scope="module")
def headless(tmp_path_factory) -> tuple[Path, dict]:
    """A bag of a second configuration (5 robots, RND, no fuel cost) and its run's summary."""
    cfg = bagmaker.small_config(robots=5, duration_s=15.0, selector="rnd", cost="none")
    path = tmp_path_factory.mktemp("headless") / "rnd.mcap"
    return path, bagmaker.make_bag(path, cfg, seed=4)


def report(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(["report", *map(str, argv)])
    out, err = capsys.readouterr()
    return code, out, err


def assert_png(path: Path) -> None:
    assert path.is_file() and path.stat().st_size > 1000, path
    with Image.open(path) as im:
        assert im.format == "PNG" and im.width > 100 and im.height > 100


# ------------------------------------------------------------ recorded by ROS


def test_report_of_recorded_bag_equals_run_summary(recorded, tmp_path, capsys):
    bag, run_summary = recorded
    code, out, err = report(capsys, bag, "--out", tmp_path, "--json", "--snapshots", "0,10,20")
    assert code == 0, err
    assert json.loads(out) == run_summary
    assert json.loads((tmp_path / "summary.json").read_text()) == run_summary
    assert "equal the run's /trial/summary" in err
    for name in PICTURES + ("arena_0s.png", "arena_10s.png", "arena_20s.png"):
        assert_png(tmp_path / name)
    assert "Traceback" not in err


def test_recomputed_fields_come_from_the_per_tick_messages(recorded):
    """The summary message is only compared with, never copied: a report with that
    message's numbers altered still gives the run's numbers."""
    bag, run_summary = recorded
    run = read_run(bag)
    run.recorded_summary = dict(run.recorded_summary, pucks_delivered=-1, conflicts=-1,
                                fuel_spent=-1.0, events_digest="x")
    assert recompute_summary(run).to_dict() == run_summary


def test_animation_of_recorded_bag(recorded, tmp_path, capsys):
    bag, _ = recorded
    gif = tmp_path / "run.gif"
    code, _, err = report(capsys, bag, "--out", tmp_path, "--no-plots", "--animate", gif,
                          "--every", "25", "--fps", "5")
    assert code == 0, err
    with Image.open(gif) as im:
        assert im.format == "GIF" and im.n_frames == 9  # ticks 0, 25, ..., 200
    assert not (tmp_path / "deliveries.png").exists()
    assert (tmp_path / "summary.json").is_file()


# ------------------------------------------------------------ headless bags


def test_headless_bag_summary_equals_headless_run(headless, tmp_path, capsys):
    bag, summary = headless
    cfg = bagmaker.small_config(robots=5, duration_s=15.0, selector="rnd", cost="none")
    assert run_trial(cfg, 4).summary.to_dict() == summary
    code, out, err = report(capsys, bag, "--out", tmp_path, "--json", "--no-plots")
    assert code == 0, err
    assert json.loads(out) == summary
    assert summary["fuel_spent"] == 0.0 and summary["conflicts"] > 0


def test_q_plot_without_q_values(headless, tmp_path, capsys):
    """RND keeps no Q-values: the EI/Q picture is still written (with a note)."""
    bag, _ = headless
    code, _, err = report(capsys, bag, "--out", tmp_path)
    assert code == 0, err
    for name in PICTURES:
        if name != "fuel.png":
            assert_png(tmp_path / name)
    assert not (tmp_path / "fuel.png").exists()  # no costs: no flat fuel line (index.html says so)


# ------------------------------------------------------------ damaged input


def test_truncated_bag_is_reported_and_summarized_up_to_the_cut(recorded, tmp_path, capsys):
    bag, run_summary = recorded
    cut = tmp_path / "cut.mcap"
    bagmaker.cut_bag(bag, cut, 0.6)
    reader = open_bag(cut)
    assert reader.truncated
    read = sum(1 for _ in reader.iter_messages())
    code, out, err = report(capsys, cut, "--out", tmp_path / "r", "--json")
    assert code == 0, err
    warnings = [line for line in err.splitlines() if "warning" in line]
    assert len(warnings) == 1 and warnings[0].startswith("ei-forage: warning: bag truncated at")
    assert f"{read} messages read" in warnings[0]
    assert all(line.startswith(("ei-forage: ", "report: ")) for line in err.splitlines()), err
    partial = json.loads(out)
    full = read_run(bag)
    part = read_run(cut)
    assert 0 < part.last_tick < full.last_tick
    # every delivery and event before the cut is there, nothing after it
    assert part.delivery_ticks == [t for t in full.delivery_ticks if t < part.last_tick]
    assert partial["pucks_delivered"] == len(part.delivery_ticks)
    full_events = {(e.robot, e.index): e for e in full.events}
    assert all(full_events[(e.robot, e.index)] == e for e in part.events)
    assert partial["conflicts"] == len(part.events) <= run_summary["conflicts"]
    # the config survives the cut: the recorder writes it at the start of the bag too
    assert partial["robots"] == 3 and partial["selector"] == "ei"
    assert partial["seed"] == run_summary["seed"] and partial["cost"] == run_summary["cost"]
    for name in PICTURES:
        assert_png(tmp_path / "r" / name)
    assert "Traceback" not in err


def test_truncated_bag_strict_exits_2(recorded, tmp_path, capsys):
    bag, _ = recorded
    cut = tmp_path / "cut.mcap"
    bagmaker.cut_bag(bag, cut, 0.5)
    code, out, err = report(capsys, cut, "--out", tmp_path / "r", "--strict")
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("ei-forage: error: bag is truncated")


def _other_bag(path: Path) -> None:
    with BagWriter(path) as bag:
        bag.add_topic("/chatter", "std_msgs/msg/String", qos_profiles_yaml())
        bag.write("/chatter", b"\x00\x01\x00\x00\x03\x00\x00\x00hi\x00", 0)


@pytest.mark.parametrize("damage, expected", [
    ("text", "not an MCAP file"),
    ("empty", "bag file is empty"),
    ("other_topics", "topics not in bag"),
    ("missing", "bag not found"),
    ("header_only", "bag is truncated"),
])
def test_unusable_input_is_one_error_line_and_exit_2(recorded, tmp_path, capsys, damage,
                                                    expected):
    path = tmp_path / "bad.mcap"
    if damage == "text":
        path.write_text("this is not a bag\n")
    elif damage == "empty":
        path.write_bytes(b"")
    elif damage == "other_topics":
        _other_bag(path)
    elif damage == "header_only":
        path.write_bytes(recorded[0].read_bytes()[:5])
    code, out, err = report(capsys, path, "--out", tmp_path / "r")
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("ei-forage: error: ") and expected in err
    assert not (tmp_path / "r").exists()


def test_errors_in_a_real_process_have_no_traceback(tmp_path):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"SQLite format 3\x00" + bytes(100))
    proc = subprocess.run([sys.executable, "-m", "ei_sim.cli.main", "report", str(bad)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.startswith("ei-forage: error: not an MCAP file") and "SQLite" in proc.stderr
    assert "Traceback" not in proc.stderr and proc.stderr.count("\n") == 1


def test_bad_animation_name_is_a_usage_error(recorded, tmp_path, capsys):
    code, _, err = report(capsys, recorded[0], "--animate", tmp_path / "x.avi")
    assert code == 2 and "give a .gif" in err


def test_a_summary_message_that_disagrees_is_flagged(tmp_path, capsys):
    cfg = bagmaker.small_config(robots=3, duration_s=8.0)
    bag = tmp_path / "odd.mcap"
    summary = bagmaker.make_bag(bag, cfg, seed=2, summary_override={"pucks_delivered": 99})
    code, out, err = report(capsys, bag, "--out", tmp_path / "r", "--json", "--no-plots")
    assert code == 0 and json.loads(out) == summary  # the bag's numbers, not the message's
    assert f"pucks_delivered: bag {summary['pucks_delivered']} vs run 99" in err
    code, _, _ = report(capsys, bag, "--out", tmp_path / "r", "--no-plots", "--check")
    assert code == 1


def test_report_needs_no_ros_runtime(recorded, tmp_path):
    """rclpy and every message package blocked: the report still runs, pictures too."""
    bag, run_summary = recorded
    code = ("import sys\n"
            "for name in ('rclpy', 'std_msgs', 'geometry_msgs', 'rosgraph_msgs',\n"
            "             'visualization_msgs', 'builtin_interfaces', 'mcap_ros2'):\n"
            "    sys.modules[name] = None\n"
            "from ei_sim.cli.main import main\n"
            f"sys.exit(main(['report', {str(bag)!r}, '--out', {str(tmp_path)!r}, '--json']))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout) == run_summary
    for name in PICTURES:
        assert_png(tmp_path / name)


# ------------------------------------------------------------ damaged bags (issue 14)


def test_flipped_bytes_are_found_by_crc_and_reported_as_damage(headless, tmp_path, capsys):
    """A chunk whose bytes were flipped fails its CRC: reading stops there, what came before
    it is reported, and nothing impossible is (never more than the run delivered)."""
    import random

    bag, summary = headless
    data = bytearray(bag.read_bytes())
    rng = random.Random(3)
    outcomes = []
    for trial in range(8):
        damaged = bytearray(data)
        at = rng.randrange(len(data) // 3, 2 * len(data) // 3)  # inside the chunks
        for k in range(4):
            damaged[at + k] ^= 0xFF
        path = tmp_path / f"flip{trial}.mcap"
        path.write_bytes(bytes(damaged))
        code, out, err = report(capsys, path, "--no-plots", "--json")
        assert "Traceback" not in err and code in (0, 2), err
        if code == 2:
            assert err.count("\n") == 1, err
        else:
            got = json.loads(out)
            assert 0 <= got["pucks_delivered"] <= summary["pucks_delivered"]
            assert got["conflicts"] <= summary["conflicts"]
            assert "damaged" in err or got == summary, err
        outcomes.append(code)
        reader = open_bag(path)
        n = sum(1 for _ in reader.iter_messages())
        assert reader.truncated and isinstance(reader.truncation(), BagError)
        assert "damaged" in str(reader.truncation()) and n < sum(1 for _ in open_bag(bag).iter_messages())
    assert 0 in outcomes  # at least some damaged bags are still summarized up to the damage


def test_the_diagnostics_line_takes_only_the_simulators_layout():
    from ei_sim.bags.summary import describe_diagnostics

    assert describe_diagnostics(None) is None
    assert describe_diagnostics({"dropped": {}, "dead": [], "missing_final": []}) is None
    line = describe_diagnostics({"dropped": {"/robot_0/command": 8}, "dead": [1]})
    assert line == "messages dropped by the simulator: /robot_0/command 8; robots declared dead: [1]"
    for bad in ({"dropped": [1, 2]}, {"dropped": {"/t": -1}}, {"dropped": {"/t": 1.5}},
                {"dropped": {"/t": True}}):
        assert "not the simulator's layout" in describe_diagnostics(bad)
    many = describe_diagnostics({"dropped": {f"/t{k}": 1 for k in range(50)}})
    assert many.endswith("and 30 more topics")
