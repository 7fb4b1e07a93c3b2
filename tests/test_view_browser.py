"""``ei-forage launch --view`` in a real browser: headless Chromium (Debian's
``chromium`` and ``chromium-driver``, installed here with apt-get when missing and we are
root; skipped with the reason otherwise), driven by Selenium with the driver's path given
(no selenium-manager, nothing downloaded).  The page is loaded during a lockstep run; the
test waits until it drew the robots, lets the run end, and checks the page's delivered
count (decoded by the page from ``/world/pucks``) against the run's own summary.  A
screenshot is kept in ``out/test-artifacts/view.png``."""

from __future__ import annotations

import json
import os
import secrets
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("foxglove")
pytest.importorskip("rclpy")
selenium = pytest.importorskip("selenium")

sys.path.insert(0, str(Path(__file__).parent))
from support.helpers import wait_for  # noqa: E402
from test_live import VIEW_LINE, LiveRun  # noqa: E402

CHROMIUM, CHROMEDRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"
ARTIFACTS = Path(__file__).resolve().parents[1] / "out" / "test-artifacts"


@pytest.fixture(scope="session")
def chromium():
    """Chromium and its driver; installed with apt-get when missing (root only)."""
    if not (os.path.exists(CHROMIUM) and os.path.exists(CHROMEDRIVER)):
        if os.geteuid() != 0 or shutil.which("apt-get") is None:
            pytest.skip("chromium/chromium-driver missing and not root: cannot apt-get them")
        env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
        r = subprocess.run(["apt-get", "install", "-y", "-q", "chromium", "chromium-driver"],
                           capture_output=True, text=True, env=env, timeout=900)
        if r.returncode != 0:
            subprocess.run(["apt-get", "update", "-q"], capture_output=True, env=env, timeout=600)
            r = subprocess.run(["apt-get", "install", "-y", "-q", "chromium", "chromium-driver"],
                               capture_output=True, text=True, env=env, timeout=900)
        if r.returncode != 0 or not os.path.exists(CHROMEDRIVER):
            pytest.skip(f"could not install chromium: {r.stderr.strip().splitlines()[-1:]}")
    return CHROMIUM, CHROMEDRIVER


@pytest.fixture
def browser(chromium, tmp_path):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium[0]
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--window-size=1000,760", f"--user-data-dir={tmp_path / 'profile'}",
                "--no-first-run", "--disable-extensions"):
        opts.add_argument(arg)
    driver = webdriver.Chrome(service=Service(executable_path=chromium[1]), options=opts)
    yield driver
    driver.quit()



def _wait(pred, timeout: float, what: str):
    return wait_for(pred, timeout, what, step=0.1)


def test_view_draws_the_run_and_counts_its_deliveries(ros_domain, browser):
    trial = ["--robots", "5", "--selector", "ei", "--duration", "240", "--seed", "3"]
    run = LiveRun(["launch", *trial, "--json", "--foxglove", "0", "--view", "0"],
                  secrets.token_hex(6))
    try:
        url = run.url(VIEW_LINE)
        browser.get(url)
        state = lambda: browser.execute_script("return window.eiView || null")  # noqa: E731
        _wait(lambda: (state() or {}).get("robotsDrawn") == 5, 60, "the 5 robots to be drawn")
        during = state()
        out, err = run.finish()
        assert run.p.returncode == 0, err
    finally:
        run.kill()
    summary = json.loads(out)
    assert during["summary"] is None  # loaded while the run was going on
    final = _wait(lambda: (state() or {}).get("summary") and state(), 20, "the summary on the page")
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    browser.save_screenshot(str(ARTIFACTS / "view.png"))
    assert final["errors"] == 0
    assert final["summary"]["pucks_delivered"] == summary["pucks_delivered"]
    assert final["delivered"] == summary["pucks_delivered"]  # the page's own count
    assert int(browser.find_element("id", "delivered").text) == summary["pucks_delivered"]
    assert abs(final["simTime"] - summary["duration_s"]) < 1e-6
    assert final["robotsDrawn"] == 5 and final["markers"]["robots"]["colors"]
    assert (ARTIFACTS / "view.png").stat().st_size > 5000


def test_view_joined_mid_run_shows_the_robots_in_their_methods(ros_domain, browser, tmp_path):
    """A page that joins a replay paused mid-run (nothing more is sent while paused, so
    what it draws came with its join) draws the arena, the home and every robot in the
    colour of the method the bag says it uses at the markers' tick, shows the run's
    selector, seed and method shares; its resume button and speed control play the rest.
    The screenshot is docs/figures/live_view_joined.png's source."""
    import numpy as np
    from support.bagmaker import make_bag, small_config
    from support.foxglove_client import FoxgloveClient

    from ei_msgs_py import codecs, topics
    from ei_sim.bags.summary import method_at, read_run

    bag = tmp_path / "run.mcap"
    n = 12
    make_bag(bag, small_config(robots=n, duration_s=40.0, cost="none"), seed=3)
    recorded = read_run(bag)
    puck_ticks = np.rint(recorded.pucks.stamps_ns / codecs.dt_ns(0.1)).astype(int)

    def carried_at(tick: int) -> int:
        return int((recorded.pucks.poses[np.searchsorted(puck_ticks, tick), :, 2] == 1).sum())

    # pause where the bag has robots in a method and a puck carried
    ticks = [k for k in range(50, 300, 5) if carried_at(k) > 0]
    target = max(ticks, key=lambda k: int((method_at(recorded, k) >= 0).sum()))
    run = LiveRun(["replay", str(bag), "--rate", "1", "--delay", "0", "--foxglove", "0",
                   "--view", "0"], secrets.token_hex(6))
    control = None
    try:
        page = run.url(VIEW_LINE)
        control = FoxgloveClient(run.url(), [topics.ROBOT_POSES])
        period = codecs.dt_ns(0.1)
        _wait(lambda: control.topic(topics.ROBOT_POSES) and codecs.header_stamp_ns(
            control.topic(topics.ROBOT_POSES)[-1][1]) >= (target + 1) * period, 60, "the target tick")
        control.playback(paused=True)
        _wait(lambda: control.playback_states and control.playback_states[-1][0] == 1, 10, "paused")
        browser.get(page)  # joins now: the replay is paused, so only the join's messages come
        state = lambda: browser.execute_script("return window.eiView || null")  # noqa: E731
        seen = {}

        def complete():
            # the carried pucks drawn too: the page counts them when their message comes and
            # draws them at its next frame, which a loaded machine showed apart (10 counted, 0
            # drawn, with tier 2 on three workers)
            s = seen["last"] = state() or {}
            return (s.get("robotsDrawn") == n and s.get("run") and s["markers"].get("home")
                    and s["markers"].get("robots") and s.get("progress")
                    and s.get("carriedDrawn", 0) >= 1 and s.get("carried") == s["carriedDrawn"]
                    and (s.get("playback") or {}).get("paused") and s)

        try:
            joined = _wait(complete, 30, "the joined page's state")
        except AssertionError:
            last = seen.get("last", {})
            raise AssertionError(f"the page joined with {sorted(k for k, v in last.items() if v)}, "
                                 f"markers {sorted(last.get('markers', {}))}, "
                                 f"playback {last.get('playback')}") from None
        tick = round(joined["markersStamp"] / 0.1)
        expected = method_at(recorded, tick)
        colours = np.array(joined["markers"]["robots"]["colors"], dtype=float)
        want = np.array([codecs.method_rgba(int(m)) for m in expected])
        assert np.allclose(colours, want, atol=1e-6), (tick, expected)
        assert (expected >= 0).sum() >= 2  # some robots in a method in the picture
        home_d = 2 * recorded.config.world.home_radius
        assert abs(joined["markers"]["home"]["scale"][0] - home_d) < 1e-9  # the home region drawn
        run_text = browser.find_element("id", "run").text
        assert "selector ei" in run_text and "seed 3" in run_text and f"{n} robots" in run_text
        rows = browser.find_elements("css selector", "#shares tr")
        assert len(rows) == 4 and sum(int(r.find_elements("tag name", "td")[1].text)
                                      for r in rows) == n
        assert browser.find_element("id", "pause").text == "resume"
        # the carried pucks are drawn (on their robots) and counted (issue 32 item 16)
        pucks_tick = round(joined["simTime"] / 0.1)
        assert joined["carried"] == carried_at(pucks_tick)
        assert int(browser.find_element("id", "carried").text) == joined["carried"]
        # each colour is named once on the page: the shares table is the robots' key
        panel = browser.find_element("id", "panel").text.lower().split()
        for name in ("foraging", "noise", "aggression", "repel"):
            assert panel.count(name) == 1, (name, panel)
        assert browser.find_element("id", "panel").text.count("out of fuel") == 1
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        browser.save_screenshot(str(ARTIFACTS / "view_joined.png"))
        (ARTIFACTS / "view_joined.json").write_text(json.dumps(
            {"tick": tick, "methods": expected.tolist(), "sim_time_s": joined["simTime"]}))
        held = joined["simTime"]
        from selenium.webdriver.support.ui import Select

        Select(browser.find_element("id", "speed")).select_by_value("8")
        browser.find_element("id", "pause").click()  # resume, at 8x
        _wait(lambda: state()["simTime"] > held + 1.0, 20, "the replay to go on after resume")
        _, err = run.finish(60)
        assert run.p.returncode == 0, err
    finally:
        run.kill()
        if control is not None:
            control.close()
    final = _wait(lambda: (state() or {}).get("summary") and state(), 20, "the summary")
    assert final["errors"] == 0 and final["playback"] == {"paused": False, "speed": 8}
