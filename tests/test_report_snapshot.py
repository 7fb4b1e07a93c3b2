"""The report's end snapshot (issue 24, item 1): at the trial's last tick the robots that
were in a method are drawn in it, as the bag's commands of the last ticks say (before
the fix every robot was "foraging" at the end)."""

from __future__ import annotations

import numpy as np

from support.bagmaker import make_bag, small_config
from ei_msgs_py import codecs, topics
from ei_msgs_py.bag import open_bag

from ei_sim.bags.plots import snapshot_ticks
from ei_sim.bags.summary import method_at, read_run


def _command_methods(path, n: int, tick: int, period_ns: int) -> np.ndarray:
    """Each robot's method in its command of ``tick`` (angular.y: -1 none)."""
    out = np.full(n, -9, dtype=np.int64)
    want = [topics.command(i) for i in range(n)]
    for m in open_bag(path).iter_messages(want):
        if m.log_time_ns == tick * period_ns:
            c = codecs.decode_command(m.data)
            out[int(m.topic.split("_")[1].split("/")[0])] = int(c.method)
    return out


def test_end_snapshot_shows_the_robots_still_in_their_method(tmp_path):
    cfg = small_config(robots=15, duration_s=60.0, selector="ei", cost="none")
    bag = tmp_path / "end.mcap"
    make_bag(bag, cfg, seed=4)
    run = read_run(bag)
    end = snapshot_ticks(run, None)[-1]
    assert end == cfg.ticks == run.last_tick
    last = _command_methods(bag, cfg.robots, cfg.ticks - 1, run.period_ns)
    at_end, before = method_at(run, end), method_at(run, end - 1)
    assert (before == last).all()  # the tick before the end: the commands' own methods
    assert (before >= 0).sum() >= 3  # a busy arena: several robots coordinating
    # at the end each of them is still in its method (the trial's end cut its event)
    coordinating = before >= 0
    assert (at_end[coordinating] == before[coordinating]).all(), (at_end, before)
