"""Robots on several hosts without namespaces: the pure part (id ranges, peer lists, the
join book, the messages), bad input of ``ei-forage robots`` and ``launch --remote-robots``
(one line, exit 2), and the refusals of the join protocol on one machine (a robot host of
another version, ids the simulator runs itself, does not have, or already gave to another
host: one line on both sides), the join timeout (exit 2) and a robot host with no
simulator (exit 1, bounded).  The runs across namespaces: test_hosts_netns.py."""

from __future__ import annotations

import json
import os
from pathlib import Path
import subprocess
import sys
import time

import pytest

from ei_coordination.config import ConfigError
from ei_sim.auth import ENV_KEY_FILE, write_key_file
from ei_sim.hosts import (JoinBook, JoinRequest, TrialAnnouncement, TrialState, format_ids,
                          parse_ids, parse_peers)
from support.helpers import headless_json
from support.netns import finish, follow, wait_line

CLI = [sys.executable, "-m", "ei_sim.cli.main"]


@pytest.fixture
def shared_key(tmp_path, monkeypatch):
    """A key for the run, given to every command through EI_FORAGING_KEY_FILE."""
    path = write_key_file(tmp_path / "run.key")
    monkeypatch.setenv(ENV_KEY_FILE, str(path))
    return path


# ------------------------------------------------------------------ pure


def test_parse_ids_ranges_and_lists():
    assert parse_ids("20-23") == [20, 21, 22, 23]
    assert parse_ids("5, 0-2 ,9") == [0, 1, 2, 5, 9]
    assert parse_ids("3", robots=4) == [3]


@pytest.mark.parametrize("text, robots, words", [
    ("", None, "expected robot ids"), ("a-b", None, "not an id"), ("3-1", None, "backwards"),
    ("0-3,2", None, "overlapping ids 2"), ("1,1", None, "overlapping ids 1"),
    ("2-5", 4, "ids 4-5 are outside"), ("-1", None, "not an id"), ("1,,2", None, "not an id")])
def test_parse_ids_refuses(text, robots, words):
    with pytest.raises(ConfigError, match=words):
        parse_ids(text, robots=robots)


def test_format_ids_is_compact():
    assert format_ids([5, 0, 1, 2, 9, 10]) == "0-2,5,9-10"
    assert parse_ids(format_ids([0, 1, 2, 5, 9, 10])) == [0, 1, 2, 5, 9, 10]


def test_parse_peers():
    assert parse_peers("10.0.0.2, robot-a.lab,fe80::1") == ["10.0.0.2", "robot-a.lab", "fe80::1"]
    for bad, words in (("", "empty list"), ("a,,b", "empty entry"), ("a b", "neither"),
                       ("1.2.3.999", "neither"), ("-x", "neither"), ("a,a", "twice"),
                       (",".join(f"h{i}" for i in range(65)), "at most 64")):
        with pytest.raises(ConfigError, match=words):
            parse_peers(bad)


def _req(nonce, ids, version=None, host="h"):
    from ei_sim.hosts import PROJECT_VERSION

    return JoinRequest(nonce=nonce, version=version or PROJECT_VERSION, ids=ids, host=host)


def test_join_book_accepts_each_remote_robot_once():
    book = JoinBook(robots=6, remote=[3, 4, 5])
    assert book.request(_req("a", [3, 4], host="alpha")) == (True, "")
    assert book.missing == [5] and not book.complete
    ok, why = book.request(_req("b", [4, 5]))
    assert not ok and "robots 4, which alpha already runs" in why
    ok, why = book.request(_req("c", [1]))
    assert not ok and "which the simulator's host runs" in why
    ok, why = book.request(_req("d", [6]))
    assert not ok and "outside the trial's robots 0-5" in why
    ok, why = book.request(_req("e", [5], version="9.9/hosts-1"))
    assert not ok and "version '9.9/hosts-1' differs" in why
    assert book.request(_req("a", [3, 4])) == (True, "")  # the same request again
    assert book.request(_req("f", [5])) == (True, "")
    assert book.complete and book.owner == {3: "a", 4: "a", 5: "f"}
    assert set(book.accepted_hosts()) == {"a", "f"}


@pytest.mark.parametrize("state", list(TrialState))
def test_every_state_of_the_protocol_round_trips(state):
    """One table of states for both sides: each one, "over" among them, survives the
    announcement's JSON (today's main refused "over" on the robot hosts' side)."""
    a = TrialAnnouncement(version="v", config="{}", seed=1, run_token=2, remote=[1], state=state)
    b = TrialAnnouncement.from_json(a.to_json())
    assert b.state is state and json.loads(a.to_json())["state"] == state.value
    assert TrialAnnouncement.from_json(json.dumps(dict(json.loads(a.to_json()),
                                                       state=state.value))).state is state


def test_a_closed_book_refuses_every_request_with_its_reason():
    for state, words in ((TrialState.RUNNING, "has started already"),
                         (TrialState.OVER, "the trial is over"),
                         (TrialState.ABORTED, "gave up")):
        book = JoinBook(robots=4, remote=[2, 3], state=state)
        ok, why = book.request(_req("late", [2]))
        assert not ok and words in why and book.owner == {}


def test_messages_round_trip_and_refuse_garbage():
    a = TrialAnnouncement(version="v", config="{}", seed=7, run_token=3, remote=[2],
                          replies={"n1": {"ids": [2]}, "n2": {"refused": "no"}})
    b = TrialAnnouncement.from_json(a.to_json())
    assert b == a and b.reply_to("n1") == ([2], None) and b.reply_to("n2") == (None, "no")
    assert b.reply_to("n3") == (None, None)
    r = _req("n", [1, 2])
    assert JoinRequest.from_json(r.to_json()) == r
    bad = ["", "[]", "{", json.dumps({"nonce": 1, "version": "v", "ids": [1]}),
           json.dumps({"nonce": "n", "version": "v", "ids": [-1]}),
           json.dumps({"nonce": "n", "version": "v", "ids": [True]})]
    for text in bad:
        with pytest.raises(ValueError):
            JoinRequest.from_json(text)
    # nesting too deep for the JSON parser, within the size limit: one line, not a
    # RecursionError (the protocol's messages and the envelopes share one reader)
    deep = "[" * 100_000 + "]" * 100_000
    for parse in (JoinRequest.from_json, TrialAnnouncement.from_json):
        with pytest.raises(ValueError, match="nested too deep"):
            parse(deep)
    d = json.loads(a.to_json())
    for key, value in (("seed", -1), ("run_token", 2**60), ("state", "x"), ("replies", [])):
        with pytest.raises(ValueError):
            TrialAnnouncement.from_json(json.dumps(dict(d, **{key: value})))


def test_network_env(tmp_path):
    from ei_ros.dds import HOSTS_PROFILE, isolated_env, network_env

    base = {"PATH": "/bin", "ROS_LOCALHOST_ONLY": "1", "ROS_LOG_DIR": str(tmp_path)}
    e = network_env(9, None, base)
    assert e["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET" and "ROS_STATIC_PEERS" not in e
    # the hosts' profile: HOSTS_PROFILE's writer times, and Fast DDS's log in ROS's log dir
    profile = Path(e["FASTDDS_DEFAULT_PROFILES_FILE"])
    assert profile.parent == tmp_path and HOSTS_PROFILE.exists()
    text = profile.read_text()
    assert "<heartbeat_period><sec>0</sec><nanosec>50000000</nanosec>" in text
    assert f"<value>{tmp_path / 'fastdds.log'}</value>" in text
    e = network_env(9, ["10.0.0.2", "b"], dict(base, FASTDDS_DEFAULT_PROFILES_FILE="/mine.xml"))
    assert e["ROS_STATIC_PEERS"] == "10.0.0.2;b" and e["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert e["FASTDDS_DEFAULT_PROFILES_FILE"] == "/mine.xml" and "ROS_LOCALHOST_ONLY" not in e
    assert os.environ.get("FASTDDS_DEFAULT_PROFILES_FILE") != str(profile)  # no side effect
    # an environment holding our own local profile (a test's, a launcher's) gets the hosts'
    local = isolated_env(9, base)["FASTDDS_DEFAULT_PROFILES_FILE"]
    assert Path(local).name == "ei_fastdds.xml"
    e = network_env(9, None, dict(base, FASTDDS_DEFAULT_PROFILES_FILE=local))
    assert e["FASTDDS_DEFAULT_PROFILES_FILE"] == str(profile)


def test_adopt_profile_replaces_only_our_own(tmp_path, monkeypatch):
    """The launcher's and a robot host's own participant take the run's profile, unless the
    user named one: ours of an enclosing run (a test's local one) gives way to the hosts'."""
    from ei_ros.dds import adopt_profile, isolated_env, network_env

    base = {"PATH": "/bin", "ROS_LOG_DIR": str(tmp_path)}
    hosts = network_env(9, None, base)["FASTDDS_DEFAULT_PROFILES_FILE"]
    monkeypatch.setenv("FASTDDS_DEFAULT_PROFILES_FILE", isolated_env(9, base)["FASTDDS_DEFAULT_PROFILES_FILE"])
    adopt_profile({"FASTDDS_DEFAULT_PROFILES_FILE": hosts})
    assert os.environ["FASTDDS_DEFAULT_PROFILES_FILE"] == hosts
    monkeypatch.setenv("FASTDDS_DEFAULT_PROFILES_FILE", "/mine.xml")
    adopt_profile({"FASTDDS_DEFAULT_PROFILES_FILE": hosts})
    assert os.environ["FASTDDS_DEFAULT_PROFILES_FILE"] == "/mine.xml"


# ------------------------------------------------------------------ bad input


@pytest.mark.parametrize("args, words", [
    (["robots", "--ids", "0-3,3", "--domain-id", "5"], "overlapping ids 3"),
    (["robots", "--ids", "x", "--domain-id", "5"], "not an id"),
    (["robots", "--ids", "1", "--domain-id", "300"], "--domain-id must be in 0-232"),
    (["robots", "--ids", "1", "--domain-id", "5", "--peers", "a,,b"], "empty entry"),
    (["robots", "--ids", "1", "--domain-id", "5", "--peers", "no-such-host.invalid"], "cannot resolve"),
    (["robots", "--ids", "1", "--domain-id", "5", "--sim-timeout", "0"], "seconds"),
    (["robots", "--domain-id", "5"], "--ids"),
    (["launch", "--robots", "4", "--remote-robots", "2-4", "--domain-id", "5"], "ids 4 are outside"),
    (["launch", "--robots", "4", "--remote-robots", "1-2,2", "--domain-id", "5"], "overlapping ids 2"),
    (["launch", "--robots", "4", "--remote-robots", "2-3"], "needs --domain-id"),
    (["launch", "--robots", "4", "--peers", "10.0.0.1"], "--peers needs --remote-robots"),
    (["launch", "--robots", "4", "--remote-robots", "2", "--domain-id", "5", "--peers", "1..2"], "neither"),
    (["launch", "--robots", "4", "--remote-robots", "2", "--domain-id", "5", "--join-timeout", "0"], "join-timeout"),
    (["launch", "--robots", "2", "--remote-robots", "0-1", "--domain-id", "5", "-P", "1"], "0 on this host"),
])
def test_bad_input_one_line_exit_2(args, words):
    r = subprocess.run(CLI + args, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and words in r.stderr, r.stderr
    assert r.stdout == ""


def test_robots_help_names_the_flags():
    r = subprocess.run(CLI + ["robots", "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0
    for flag in ("--ids", "--domain-id", "--peers", "--sim-timeout", "--key-file", "--insecure"):
        assert flag in r.stdout


# ------------------------------------------------------------------ on one machine

OTHER_VERSION = ("import sys, ei_sim.hosts as h; h.PROJECT_VERSION = '0.0.0/hosts-0'; "
                 "from ei_sim.cli.main import main; sys.exit(main(sys.argv[1:]))")


def _robots(domain: int, ids: str, *extra: str, version: bool = True) -> subprocess.Popen:
    pre = CLI if version else [sys.executable, "-c", OTHER_VERSION]
    return subprocess.Popen(pre + ["robots", "--ids", ids, "--domain-id", str(domain),
                                   "--peers", "127.0.0.1", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))


def _done(p: subprocess.Popen, timeout: float = 60) -> tuple[int, str]:
    try:
        _, err = p.communicate(timeout=timeout)
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate()
    return p.returncode, err


@pytest.mark.alone  # seven ROS processes: not beside another test
def test_refusals_on_both_sides(ros_domain, shared_key):
    """Robots 1-2 are expected from other hosts.  A host of another version, one asking
    for robot 0 (the simulator's host runs it) or for robot 5 (no such robot), and one
    asking for robot 1 after another host got it are each refused: one line on the robot
    host (exit 2) and one on the simulator's host; then robot 2's host joins and the trial
    runs.  The join window is long (120 s) so that the refused hosts are heard however
    loaded the machine is.  They start one after another: started together, at a load of
    4-8, one of the four was never heard by the simulator (30 s), 6 of 20 runs with six busy
    loops and 2 loaded suite runs in a row, an open defect of several robot hosts started at
    once on one machine (docs/benchmarks.md, "A robot host that waits for ever")."""
    pytest.importorskip("rclpy")
    domain = ros_domain
    sim = subprocess.Popen(CLI + ["launch", "--robots", "3", "--duration", "10", "--remote-robots",
                                  "1-2", "--domain-id", str(domain), "--peers", "127.0.0.1",
                                  "--join-timeout", "120"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first, second, refused = None, None, {}
    try:
        first = follow(_robots(domain, "1", "-v"))
        wait_line(first, "joined: running robots 1", 60)
        results = {}
        for what, ids, version in (("version", "2", False), ("ours", "0", True),
                                   ("absent", "5", True), ("taken", "1", True)):
            refused[what] = _robots(domain, ids, version=version)
            results[what] = _done(refused[what])
        for what, words in (("version", "version '0.0.0/hosts-0' differs"),
                            ("ours", "which the simulator's host runs"),
                            ("absent", "outside the trial's robots 0-2"),
                            ("taken", "already runs")):
            code, err = results[what]
            assert code == 2, (what, err)
            assert err.count("\n") == 1 and "refused" in err and words in err, (what, err)
        second = _robots(domain, "2")
        assert _done(second, 120)[0] == 0
        assert finish(first, 60)[0] == 0
        code, err = _done(sim)
    finally:
        for p in [sim, first, second, *refused.values()]:
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
    assert code == 0, err
    assert sum("warning: refused robot host" in line for line in err.splitlines()) == 4, err


def test_the_join_timeout_is_one_line_and_the_waiting_host_hears_it(ros_domain, shared_key):
    """Robot 1's host and a host asking for robot 5 (no such robot) are up before the
    launcher (so their requests need only discovery); robot 2's never comes: the launcher
    refuses the second host, gives up after --join-timeout with one line that counts the
    refused host, exit 2, and the waiting host hears it and exits 1."""
    pytest.importorskip("rclpy")
    domain = ros_domain
    first = follow(_robots(domain, "1", "-v", "--sim-timeout", "120"))
    absent = follow(_robots(domain, "5", "-v", "--sim-timeout", "120"))
    sim = None
    try:
        wait_line(first, "waiting for the simulator", 60)
        wait_line(absent, "waiting for the simulator", 60)
        sim = subprocess.Popen(CLI + ["launch", "--robots", "3", "--duration", "10",
                                      "--remote-robots", "1-2", "--domain-id", str(domain),
                                      "--peers", "127.0.0.1", "--join-timeout", "15"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        code, _, herr = finish(absent, 60)
        assert code == 2 and "outside the trial's robots 0-2" in herr, herr
        code, _, herr = finish(first, 120)
        assert code == 1 and "gave up before every robot host joined" in herr, herr
        assert "joined: running robots 1" in herr, herr
        code, err = _done(sim)
    finally:
        for p in [sim, first, absent]:
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
    assert code == 2, err
    errors = [line for line in err.splitlines() if not line.startswith("ei-forage: warning:")]
    assert len(errors) == 1, err
    assert errors[0].startswith("ei-forage: error: robots 2 did not join within 15 s"), err
    assert errors[0].endswith("; 1 robot host(s) refused"), err
    assert sum("warning: refused robot host" in line for line in err.splitlines()) == 1, err


def test_a_robot_host_with_no_simulator_gives_up_bounded(ros_domain, shared_key):
    pytest.importorskip("rclpy")
    t0 = time.monotonic()
    code, err = _done(_robots(ros_domain, "1", "--sim-timeout", "2"))
    assert code == 1 and err.count("\n") == 1 and "no simulator heard within 2 s" in err, err
    assert time.monotonic() - t0 < 20


def test_a_late_robot_host_is_refused_with_one_line(ros_domain, shared_key):
    """Robot 2 joins and the trial runs; a host that asks for robot 2 once the trial is
    running is refused at once (the book is closed), one line, exit 2 (today's main
    waited and exited 1; after the end it took the "over" announcement for garbage)."""
    pytest.importorskip("rclpy")
    # the trial on its own clock (--realtime: 15 s of wall time, however fast the machine),
    # so the late host, a new process that takes a few seconds to start and discover, asks
    # while it runs; a 300 s lockstep trial was over in about 3 s on an idle machine and the
    # late host then heard no simulator at all (exit 1)
    sim = subprocess.Popen(CLI + ["launch", "--robots", "3", "--duration", "15", "--realtime",
                                  "--remote-robots", "2", "--domain-id", str(ros_domain),
                                  "--peers", "127.0.0.1", "--join-timeout", "60", "-v"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        first = _robots(ros_domain, "2")
        end = time.monotonic() + 60
        while time.monotonic() < end:  # until the launcher's join phase is over
            line = sim.stderr.readline()
            if "graph up" in line or not line:
                break
        t0 = time.monotonic()
        code, err = _done(_robots(ros_domain, "2", "--sim-timeout", "20"))
        assert code == 2 and err.count("\n") == 1, err
        assert "refused" in err and ("has started already" in err or "is over" in err), err
        assert time.monotonic() - t0 < 15
        assert _done(first)[0] == 0
        code, _ = _done(sim)
        assert code == 0
    finally:
        for p in (sim,):
            if p.poll() is None:
                p.kill()
                p.communicate()


LOSSY = [sys.executable, str(Path(__file__).parent / "support" / "lossy_host.py")]


def test_a_robot_host_that_loses_the_announcement_its_request_and_its_answer_still_joins(
        ros_domain, shared_key):
    """Once, under load, one of four robot hosts started together never got the
    announcement that answered it and waited until the test gave up (the launcher sent it
    once).  A host that loses, once each, the first announcement, its first join request
    and the first announcement that answers it (tests/support/lossy_host.py) joins all the
    same: the simulator's host repeats its announcement and the robot host its unanswered
    request (every 2 s, hosts.REPEAT_S), and the run is the headless one."""
    pytest.importorskip("rclpy")
    sim = subprocess.Popen(CLI + ["launch", "--robots", "2", "--duration", "10", "--remote-robots",
                                  "1", "--domain-id", str(ros_domain), "--peers", "127.0.0.1",
                                  "--join-timeout", "60", "--json"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    host = None
    try:
        host = subprocess.Popen(LOSSY + ["robots", "--ids", "1", "--domain-id", str(ros_domain),
                                         "--peers", "127.0.0.1", "--sim-timeout", "30", "-v"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        hcode, herr = _done(host, 90)
        out, err = sim.communicate(timeout=60)
        code = sim.returncode
    finally:
        for p in (sim, host):
            if p is not None and p.poll() is None:
                p.kill()
                p.communicate()
    for what in ("the first announcement", "the first join request",
                 "the first announcement that answers this host"):
        assert f"lossy: lost {what}\n" in herr, herr
    assert hcode == 0 and "joined: running robots 1" in herr and "the trial is over" in herr, herr
    assert code == 0, err
    assert json.loads(out) == json.loads(headless_json(["--robots", "2", "--duration", "10"]))
