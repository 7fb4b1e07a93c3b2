"""Robots on several hosts, each host a network namespace (``tests/support/netns.py``): the
simulator's host and two robot hosts on one bridge, Fast DDS over UDP only (the
namespaces share /dev/shm).  A lockstep run gives exactly ``ei-forage sim --json``; so
does one with 5% packet loss on every host and one whose robot host loses its link for
less than ``--dead-timeout``; a longer cut or a killed robot host gets its robots
declared dead and the run finishes; a robot host that cannot hear the simulator gives
up, bounded, with one line.  Every namespace, link and rule is removed at the end of
each test, also when it fails.  Skipped, with the reason, where namespaces cannot be
made (not root, no ``ip netns`` or ``nft``)."""

from __future__ import annotations

import json
import os
import re
import secrets
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

from support import netns  # noqa: E402
from support.helpers import headless_json, host_drops_line, wait_for  # noqa: E402
from support.netns import Net, finish, stderr, wait_line  # noqa: E402

from ei_msgs_py import topics  # noqa: E402
from ei_sim.auth import ENV_KEY_FILE, write_key_file  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "ei_sim.cli.main"]
PROBE = [sys.executable, str(ROOT / "tests" / "support" / "netns_probe.py")]
STRANGER = [sys.executable, str(ROOT / "tests" / "support" / "stranger.py")]
TRIAL = ["--robots", "4", "--selector", "ei", "--seed", "5"]
HOSTS = ["sim", "r1", "r2"]
WITH_STRANGER = HOSTS + ["evil"]
SPLIT = {"r1": "2", "r2": "3"}  # robots 0-1 stay on the simulator's host

_why = netns.unavailable()
pytestmark = pytest.mark.skipif(bool(_why), reason=_why or "")


@pytest.fixture
def net(request):
    netns.remove_stale()
    n = Net(getattr(request, "param", HOSTS))
    try:
        yield n
    finally:
        n.close()
        assert n.left() == [], f"namespaces left behind: {n.left()}"


@pytest.fixture(autouse=True)
def shared_key(tmp_path, monkeypatch):
    """Every host of the run gets the same key (EI_FORAGING_KEY_FILE, through _env)."""
    path = write_key_file(tmp_path / "run.key")
    monkeypatch.setenv(ENV_KEY_FILE, str(path))
    return path


def _env() -> dict[str, str]:
    env = dict(os.environ, FASTDDS_BUILTIN_TRANSPORTS="UDPv4", PYTHONUNBUFFERED="1")
    for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_STATIC_PEERS"):
        env.pop(k, None)
    return env


def _headless(duration: str) -> str:
    return headless_json([*TRIAL, "--duration", duration])


def _start(net: Net, duration: str, *, peers: bool = True, launch: list[str] = (),
           robots: list[str] = (), hosts_after: bool = False
           ) -> tuple[subprocess.Popen, dict[str, subprocess.Popen], int]:
    """The simulator's host and the two robot hosts, started; (launcher, robot hosts, domain).
    ``hosts_after``: the robot hosts only once the launcher waits for them (a host's
    ``--sim-timeout`` counts from its start, and the launcher's start-up is not what a
    short one tests)."""
    domain = secrets.randbelow(233)
    env = _env()
    a = net.addr
    sim_peers = ["--peers", f"{a['r1']},{a['r2']}"] if peers else []
    sim = net.popen("sim", CLI + ["launch"] + TRIAL + [
        "--duration", duration, "--remote-robots", "2-3", "--domain-id", str(domain),
        "--join-timeout", "60", "--json", "-v", *sim_peers, *launch], env)
    if hosts_after:
        wait_line(sim, "to join from other hosts", 120)
    hosts = {h: net.popen(h, CLI + ["robots", "--ids", ids, "--domain-id", str(domain), "-v",
                                    *(["--peers", a["sim"]] if peers else []), *robots], env)
             for h, ids in SPLIT.items()}
    return sim, hosts, domain


def _wall(err: str) -> float:
    m = re.search(r"trial done: \d+ ticks in ([\d.]+) s", err)
    assert m, err
    return float(m.group(1))


def test_robots_on_two_other_hosts_give_exactly_the_headless_result(net):
    """Subnet discovery (multicast on the bridge): exactly ``sim --json``; the robot hosts
    exit 0 and their robots' traffic crossed their links."""
    before = net.link_bytes("r1")
    sim, hosts, _ = _start(net, "20", peers=False)
    code, out, err = finish(sim, 90)
    assert code == 0, err
    assert out == _headless("20")
    for h, p in hosts.items():
        rc, _, herr = finish(p, 20)
        assert rc == 0, herr
        assert f"running robots {SPLIT[h]}" in herr and "the trial is over" in herr
    assert net.link_bytes("r1") - before > 100_000  # 200 ticks of observations and commands


def test_five_percent_loss_on_every_host_is_still_exact(net):
    for h in HOSTS:
        net.loss(h, 5)
    sim, hosts, _ = _start(net, "20")
    code, out, err = finish(sim, 120)
    assert code == 0, err
    assert out == _headless("20")
    assert all(finish(p, 20)[0] == 0 for p in hosts.values())
    assert all(net.dropped(h) > 0 for h in HOSTS)  # the rule dropped packets everywhere


def test_nothing_arrives_while_a_link_is_down(net):
    """UDP only: with the link cut, not one message gets through (none through /dev/shm)."""
    env = dict(_env(), ROS_DOMAIN_ID=str(secrets.randbelow(233)))
    pub = net.popen("sim", PROBE + ["pub", "7"], dict(env, ROS_STATIC_PEERS=net.addr["r1"]))
    sub = net.popen("r1", PROBE + ["sub", "7"], dict(env, ROS_STATIC_PEERS=net.addr["sim"]))
    time.sleep(3.5)  # start-up and discovery (the probes run 7 s)
    down = time.monotonic()
    net.link("r1", up=False)
    time.sleep(1.5)
    up = time.monotonic()
    net.link("r1", up=True)
    code, out, _ = finish(sub, 30)
    finish(pub, 30)
    times = [float(line.split()[0]) for line in out.splitlines()]
    assert any(t < down for t in times), "nothing arrived before the cut"
    assert any(t > up for t in times), "nothing arrived after the link came back"
    during = [t for t in times if down + 0.2 < t < up]
    assert during == [], f"{len(during)} messages arrived while the link was down"


def test_a_link_down_shorter_than_the_dead_timeout_waits_and_stays_exact(net):
    sim, hosts, _ = _start(net, "30", launch=["--dead-timeout", "10"])
    wait_line(sim, "graph up", 60)
    net.link("r1", up=False)
    time.sleep(2.0)
    net.link("r1", up=True)
    code, out, err = finish(sim, 90)
    assert code == 0, err
    assert out == _headless("30")  # lockstep waited: nothing lost, nothing declared dead
    assert "declared dead" not in err
    assert _wall(err) > 1.8  # the run stood still while the link was down
    assert all(finish(p, 20)[0] == 0 for p in hosts.values())


def test_a_link_down_longer_than_the_dead_timeout_declares_its_robots_dead(net):
    sim, hosts, _ = _start(net, "40", launch=["--dead-timeout", "2"])
    wait_line(sim, "graph up", 60)
    net.link("r1", up=False)
    time.sleep(3.5)  # declared dead after 2 s; back while the others still run
    net.link("r1", up=True)
    code, out, err = finish(sim, 90)
    assert code == 0, err  # the run finished without robot 2
    assert "robots declared dead (unresponsive): [2]" in err
    assert out.startswith("{") and out != _headless("40")
    rc, _, herr = finish(hosts["r1"], 30)  # it hears the end once the link is back
    assert rc == 0 and "declared them dead" in herr, herr
    assert finish(hosts["r2"], 20)[0] == 0


def test_a_killed_robot_host_is_declared_dead_and_the_run_finishes(net):
    sim, hosts, _ = _start(net, "20", launch=["--dead-timeout", "2"])
    wait_line(sim, "graph up", 60)
    os.killpg(hosts["r2"].pid, signal.SIGKILL)
    code, out, err = finish(sim, 90)
    assert code == 0, err
    assert "robots declared dead (unresponsive): [3]" in err
    assert finish(hosts["r1"], 20)[0] == 0


def test_a_robot_host_that_loses_the_simulator_gives_up_with_one_line(net):
    """The simulator's host unreachable mid-run: each robot host exits 1 after about
    ``--sim-timeout`` with one line and leaves no process; the launcher, which sees its
    remote robots go silent, declares them dead and finishes."""
    # long enough (6,000 ticks) that the link goes down mid-run however fast the graph is
    # the hosts start once the launcher waits for them: their timeout would otherwise run out
    # while a loaded machine still starts the launcher (1 of 3 loaded suite runs); and it is
    # 7 s, not 3: with 3 s a robot host once did not join on two workers (cause not shown),
    # and a host that misses the first discovery burst hears the launcher's next
    # announcement a Fast DDS announcement period (3 s) later: two periods and a second
    sim, hosts, _ = _start(net, "600", launch=["--dead-timeout", "2"], robots=["--sim-timeout", "7"],
                           hosts_after=True)
    try:
        wait_line(sim, "graph up", 60)
    except TimeoutError as e:  # which host did not join, and what it said
        raise TimeoutError(f"{e}; robot hosts: {[(h, p.poll(), stderr(p)[-400:]) for h, p in hosts.items()]}")
    net.link("sim", up=False)
    cut = time.monotonic()
    for h, p in hosts.items():
        rc, _, herr = finish(p, 30)
        assert rc == 1, herr
        assert time.monotonic() - cut < 20
        errors = [line for line in herr.splitlines() if "error" in line]
        assert len(errors) == 1 and "lost the simulator" in errors[0], herr
        left = subprocess.run(["ip", "netns", "pids", net.ns[h]], capture_output=True, text=True)
        assert left.stdout.split() == [], f"processes left on {h}: {left.stdout}"
    code, _, err = finish(sim, 60)
    assert code == 0, err
    assert "robots declared dead (unresponsive): [2, 3]" in err


def test_an_unreachable_peer_is_refused_before_anything_starts(net):
    subprocess.run(net.command("r1", ["ip", "route", "del", "default"]), check=True)
    r = subprocess.run(net.command("r1", CLI + ["robots", "--ids", "2", "--domain-id", "3",
                                                "--peers", "10.254.254.1"]),
                       env=_env(), capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "unreachable" in r.stderr, r.stderr


# ------------------------------------------------------------ a stranger on the bridge


def _forged_to(stranger: subprocess.Popen, topic: str) -> int:
    """The most subscribers of ``topic`` (besides its own) that a round of the stranger's
    forgeries has reached so far (its stderr reports, tests/support/stranger.py)."""
    found = (re.search(r"forged to (\d+) other subscribers of (\S+)$", line.strip())
             for line in stranger.err_lines)
    return max((int(m.group(1)) for m in found if m and m.group(2) == topic), default=0)


def _stranger(net: Net, domain: int, seconds: str, ids: str = "2,3") -> subprocess.Popen:
    """The hostile neighbour (tests/support/stranger.py) on host "evil", same domain, subnet
    discovery: it finds every participant on the bridge, as a neighbour would."""
    env = dict(_env(), ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET")
    return net.popen("evil", STRANGER + [seconds, ids], env)


@pytest.mark.parametrize("net", [WITH_STRANGER], indirect=True)
def test_a_strangers_junk_heartbeats_do_not_keep_a_robot_host_alive(net):
    """Main before issue 25: the robot host never exited while the stranger published."""
    domain = secrets.randbelow(233)
    evil = _stranger(net, domain, "40", "1")
    time.sleep(2.0)
    t0 = time.monotonic()
    host = net.popen("r1", CLI + ["robots", "--ids", "1", "--domain-id", str(domain),
                                  "--sim-timeout", "4"], _env())
    rc, _, err = finish(host, 40)
    assert rc in (1, 2) and "no simulator heard within 4 s" in err, err
    assert (rc == 2) == ("fail authentication" in err), err  # forgeries heard (test_auth.py)
    assert time.monotonic() - t0 < 30
    os.killpg(evil.pid, signal.SIGKILL)


@pytest.mark.parametrize("net", [WITH_STRANGER], indirect=True)
def test_a_stranger_host_takes_no_ids_is_counted_and_the_run_is_exact(net):
    """Forged join requests for the remote robots (bare and sealed under another key),
    forged announcements and heartbeats, and replays of everything it hears: no ids
    taken, all of it dropped and counted on both sides, ``--json`` the headless one.

    The robot hosts start first and wait for a trial until a round of the stranger's
    forgeries has reached both (its own report of its matched subscribers): each then has
    something to drop, however fast the run that follows.  (Started after the launcher, a
    host of a fast idle machine could join, run its robot and finish before it had
    discovered the stranger, and had nothing to drop.)  The simulator hears the stranger
    from its start through the join and a 60-s run: measured beside two busy loops, the
    stranger's forgeries reached the hosts 1.5-4.8 s after they started and the launcher
    1.4-3.0 s after it started, which lived 11-14 s."""
    domain = secrets.randbelow(233)
    evil = _stranger(net, domain, "120")
    env = _env()
    hosts = {h: net.popen(h, CLI + ["robots", "--ids", ids, "--domain-id", str(domain),
                                    "--sim-timeout", "120", "-v"], env)
             for h, ids in SPLIT.items()}
    wait_for(lambda: _forged_to(evil, topics.TRIAL_CONFIG) >= 2, 90,
             "a round of the stranger's forgeries reaching both robot hosts")
    sim = net.popen("sim", CLI + ["launch"] + TRIAL + [
        "--duration", "60", "--remote-robots", "2-3", "--domain-id", str(domain),
        "--join-timeout", "60", "--json", "-v"], env)
    code, out, err = finish(sim, 120)
    ended = {h: finish(p, 30) for h, p in hosts.items()}
    # the stranger was at it the whole run; SIGTERM: it stops and prints what it sent
    # (it runs out its 120 s long after everyone else has finished)
    evil.terminate()
    sent = finish(evil, 30)[1]
    assert code == 0, err
    assert out == _headless("60")
    assert "joined with robots 2" in err and "joined with robots 3" in err
    assert "robot host evil:1 joined" not in err
    warning = next(line for line in err.splitlines() if "malformed messages dropped" in line)
    for why in ("unauthenticated", "malformed"):
        assert f"/trial/join ({why})" in warning, warning
    replays = ["/trial/join (replayed)" in warning]
    assert json.loads(sent)["replayed"] > 0 and json.loads(sent)["forged"] > 0
    for h, (rc, _, herr) in ended.items():
        assert rc == 0, herr
        assert f"running robots {SPLIT[h]}" in herr and "the trial is over" in herr
        drops = host_drops_line(herr)
        assert "unauthenticated" in drops, drops
        replays.append("replayed" in drops)
    assert any(replays), "no replay was counted anywhere"  # the stranger replays every second


def test_a_wrong_key_is_one_line_and_exit_2_on_both_sides(net, tmp_path):
    other = write_key_file(tmp_path / "other.key")
    domain = secrets.randbelow(233)
    env = _env()
    a = net.addr
    sim = net.popen("sim", CLI + ["launch"] + TRIAL + [
        "--duration", "10", "--remote-robots", "2-3", "--domain-id", str(domain),
        "--peers", f"{a['r1']},{a['r2']}", "--join-timeout", "15"], env)
    host = net.popen("r1", CLI + ["robots", "--ids", "2-3", "--domain-id", str(domain),
                                  "--peers", a["sim"], "--key-file", str(other),
                                  "--sim-timeout", "10"], env)
    rc, _, herr = finish(host, 60)
    assert rc == 2 and herr.count("\n") == 1 and "fail authentication" in herr, herr
    code, _, err = finish(sim, 60)
    assert code == 2 and err.count("\n") == 1, err
    assert "did not join" in err and "failed authentication" in err
