"""What the tools say as they work (issue 24, item 12): a ``--density`` run names the
world it built (one stderr line), ``sweep --dry-run`` estimates its time from trials
measured now, ``report --animate`` shows a progress bar of its frames."""

from __future__ import annotations

import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from support.bagmaker import make_bag, small_config  # noqa: E402

from ei_sim.cli.main import main  # noqa: E402


def test_density_run_names_its_world(capsys):
    assert main(["sim", "--robots", "39", "--density", "paper", "--duration", "1", "--json"]) == 0
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if "--density" in line]
    assert lines == ["ei-forage: --density paper: 39 robots in a 5 m x 5 m arena, 40 pucks "
                     "(20 stationary, 20 moving), 1 home (radius 0.4 m) at (0.60, 0.60) m"]


def test_dry_run_estimates_the_time(capsys, tmp_path):
    assert main(["sweep", "quick", "--dry-run", "--out", str(tmp_path / "q")]) == 0
    out = capsys.readouterr().out
    m = re.search(r"time estimate: about ([\d.]+) (s|min|h) on (\d+) worker\(s\) \(([\d.]+) (s|min|h) "
                  r"of trials; measured now on this machine, a 10 s trial per group size: (.*)\)", out)
    assert m, out
    assert re.fullmatch(r"(\d+ robots \d+x real time)(, \d+ robots \d+x real time)*", m.group(6))


def test_animate_shows_its_progress(capsys, tmp_path):
    bag = tmp_path / "run.mcap"
    make_bag(bag, small_config(robots=3, duration_s=5.0))
    assert main(["report", str(bag), "--out", str(tmp_path / "r"), "--no-plots",
                 "--animate", str(tmp_path / "a.gif"), "--every", "10", "--progress"]) == 0
    err = capsys.readouterr().err
    bars = re.findall(r"animation: +\d+%\|[^|]*\| (\d)/6 \[[^]]*frame/s\]", err)
    # the bar of the 6 frames (ticks 0, 10, ..., 50) is shown; how many of its updates
    # appear depends on how fast the frames are drawn (tqdm refreshes at most every 0.1 s)
    assert bars and bars[0] == "0", err
    assert "animation: " + str(tmp_path / "a.gif") + " (6 frames" in err
