"""A run's bag (issue 24, items 4 and 11): written under a partial name and renamed only
when the run finished, so a cut run never overwrites a finished bag; a bag that stops
before the trial's end is reported as cut short, and where; chunks are compressed and
the bag reads back with mcap's reader and with rosbags."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from support.bagmaker import make_bag, small_config
from ei_msgs_py import codecs, topics
from ei_msgs_py.bag import open_bag

from ei_sim.ros.run_bag import COMPRESSION, RunBagWriter, open_run_bag, partial_path

CLI = [sys.executable, "-m", "ei_sim.cli.main"]


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    """A finished 20 s bag of 3 robots (its summary message included), and its summary."""
    path = tmp_path_factory.mktemp("good") / "source.mcap"
    cfg = small_config(robots=3, duration_s=20.0)
    return path, cfg, make_bag(path, cfg, seed=1)


def _record(source, target, cfg, until_s: float | None) -> RunBagWriter:
    """Record ``source`` again through the recorders' writer, up to ``until_s`` (a run
    stopped there: no summary), or whole."""
    reader = open_bag(source)
    custom = reader.metadata()["custom_data"]
    bag, _ = open_run_bag(str(target), custom["ei.config"], int(custom["ei.seed"]), cfg.robots,
                          5, int(cfg.world.dt * 1e9))
    for m in reader.iter_messages():
        if until_s is not None and (m.log_time_ns > until_s * 1e9 or m.topic == topics.SUMMARY):
            continue
        bag.write(m.topic, m.data, m.log_time_ns)
    bag.close()
    return bag


def test_partial_path():
    assert partial_path("out/demo.mcap").as_posix() == "out/demo.partial.mcap"
    assert partial_path("run").as_posix() == "run.partial.mcap"


def test_a_cut_run_leaves_the_finished_bag_alone(good, tmp_path):
    source, cfg, _ = good
    final = tmp_path / "demo.mcap"
    final.write_bytes(source.read_bytes())  # the previous, finished run
    before = final.read_bytes()
    bag = _record(source, final, cfg, until_s=8.0)  # Ctrl-C at 8 s
    assert final.read_bytes() == before
    assert bag.path == partial_path(final) and bag.path.exists()
    reader = open_bag(bag.path)
    assert reader.indexed and not reader.truncated  # a finished file, only the run is cut


def test_a_finished_run_replaces_the_bag_and_names_itself(good, tmp_path):
    source, cfg, _ = good
    final = tmp_path / "demo.mcap"
    final.write_bytes(b"an older run")
    _record(source, final, cfg, until_s=8.0)
    bag = _record(source, final, cfg, until_s=None)
    assert bag.path == final and not partial_path(final).exists()
    meta = open_bag(final).rosbag2_metadata()
    assert meta["relative_file_paths"] == ["demo.mcap"]


def test_report_says_a_bag_is_cut_short_and_where(good, tmp_path):
    source, cfg, _ = good
    bag = _record(source, tmp_path / "cut.mcap", cfg, until_s=8.0)
    r = subprocess.run(CLI + ["report", str(bag.path), "--no-plots", "--json"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    warning = [ln for ln in r.stderr.splitlines() if "cut short" in ln]
    assert len(warning) == 1, r.stderr
    assert "sim time 8.0 s of the trial's 20 s" in warning[0]
    summary = json.loads(r.stdout)
    assert summary["delivered_at"] == {"10": None, "20": None}
    # the whole bag is not cut
    r = subprocess.run(CLI + ["report", str(source), "--no-plots"], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0 and "cut short" not in r.stderr, r.stderr


def test_run_bags_are_compressed_and_read_back_by_mcap_and_rosbags(good, tmp_path):
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader

    source, cfg, summary = good
    bag = _record(source, tmp_path / "z.mcap", cfg, until_s=None)
    assert COMPRESSION in ("zstd", "lz4")
    with open(bag.path, "rb") as f:
        reader = make_reader(f)
        chunks = reader.get_summary().chunk_indexes
        assert chunks and {c.compression for c in chunks} == {COMPRESSION}
        n_mcap = sum(1 for _ in reader.iter_messages())
    assert bag.path.stat().st_size < source.stat().st_size / 2  # the source is uncompressed
    assert n_mcap == open_bag(source).message_count
    with AnyReader([bag.path]) as r:
        assert r.message_count == n_mcap
        conn = [c for c in r.connections if c.topic == topics.SUMMARY]
        (_, _, raw), = list(r.messages(connections=conn))
        msg = r.deserialize(raw, conn[0].msgtype)
    assert json.loads(msg.data)["pucks_delivered"] == summary["pucks_delivered"]


def test_a_bag_names_the_numbers_it_holds(good, tmp_path):
    """issue 32 item 10: the bag's custom data says what a command's axes carry (a Twist
    cannot label them: linear.y is the run token, angular.z the turn rate asked for, before
    the clamp) and what the observation's values and the pucks' z are; and every
    observation in it names its fields in ``layout.dim[1]``."""
    source, cfg, _ = good
    bag = _record(source, tmp_path / "named.mcap", cfg, until_s=None)
    reader = open_bag(bag.path)
    custom = reader.metadata()["custom_data"]
    assert "twist.linear.y = the run token" in custom["ei.fields.command"]
    assert "before the simulator clamps" in custom["ei.fields.command"]
    assert custom["ei.fields.observation"].endswith(codecs.OBS_FIELDS)
    assert "1 carried" in custom["ei.fields.pucks"]
    # the same in the rosbag2 metadata record a finished bag ends with
    assert reader.rosbag2_metadata()["custom_data"]["ei.fields.command"] == custom["ei.fields.command"]
