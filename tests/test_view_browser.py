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
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = pred()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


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
