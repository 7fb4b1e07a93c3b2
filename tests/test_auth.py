"""Who may join a multi-host run (:mod:`ei_sim.auth`, docs/hosts.md "The shared key"): the
key file (``ei-forage keygen``: owner-only, never overwritten; a bad one is one line), the
sealed envelope (a forgery, a replay, another run's message, a wrong key are each dropped
and counted), the commands without a key (one line saying how to make one, exit 2) and,
on one machine, a stranger on the run's domain: its junk heartbeats keep no robot host
alive, its forged and replayed messages take no ids, the run gives the headless result;
a wrong key is one line and exit 2 on both sides.  Across namespaces:
test_hosts_netns.py."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ei_coordination.config import ConfigError
from ei_sim import auth
from ei_sim.auth import ENV_KEY_FILE, Envelope, Opener, Sealer, load_key, write_key_file
from support.helpers import headless_json, host_drops_line

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "ei_sim.cli.main"]
STRANGER = [sys.executable, str(ROOT / "tests" / "support" / "stranger.py")]
KEY = bytes(range(32))


# ------------------------------------------------------------------ the key file


def test_keygen_writes_a_fresh_owner_only_key_and_never_overwrites(tmp_path):
    a, b = tmp_path / "a.key", tmp_path / "b.key"
    for p in (a, b):
        r = subprocess.run(CLI + ["keygen", str(p)], capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, r.stderr
        assert stat.S_IMODE(p.stat().st_mode) == 0o600
    assert len(load_key(a)) == 32 and load_key(a) != load_key(b)
    before = a.read_bytes()
    r = subprocess.run(CLI + ["keygen", str(a)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "exists already" in r.stderr
    assert a.read_bytes() == before
    assert sorted(x.name for x in tmp_path.iterdir()) == ["a.key", "b.key"]  # no temporary left


def test_keygen_into_a_missing_directory_is_one_line(tmp_path):
    r = subprocess.run(CLI + ["keygen", str(tmp_path / "no" / "k.key")], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "cannot write key file" in r.stderr


def test_load_key_refuses_what_is_not_an_owner_only_key(tmp_path):
    good = write_key_file(tmp_path / "k")
    open_to_all = tmp_path / "open"
    open_to_all.write_text(good.read_text())
    open_to_all.chmod(0o644)
    short = tmp_path / "short"
    short.write_text("abcd\n")
    short.chmod(0o600)
    os.mkfifo(tmp_path / "fifo", 0o600)
    for path, words in ((open_to_all, "chmod 600"), (short, "does not hold a key"),
                        (tmp_path / "fifo", "not a regular file"), (tmp_path, "not a regular file"),
                        (tmp_path / "none", "keygen")):
        with pytest.raises(ConfigError, match=words):
            load_key(path)


def test_key_for_run_needs_a_key_or_insecure(tmp_path, monkeypatch):
    monkeypatch.delenv(ENV_KEY_FILE, raising=False)
    with pytest.raises(ConfigError, match="ei-forage keygen"):
        auth.key_for_run(None, False, "robots")
    assert auth.key_for_run(None, True, "robots") is None
    path = write_key_file(tmp_path / "k")
    monkeypatch.setenv(ENV_KEY_FILE, str(path))
    assert auth.key_for_run(None, False, "robots") == load_key(path)
    with pytest.raises(ConfigError, match="contradict"):
        auth.key_for_run(str(path), True, "robots")


# ------------------------------------------------------------------ envelopes


def test_a_sealed_message_opens_once_and_only_under_its_key_and_run():
    seal = Sealer(KEY, "beat", "sim")
    first, second = seal.seal("1", 7), seal.seal("2", 7)
    o = Opener(KEY)
    assert o.open(first).body == "1" and o.open(second).body == "2"
    assert o.open(first) is None and o.open(second) is None  # replays
    assert o.dropped == {"replayed": 2}
    assert Opener(KEY).open(first, tokens={8}) is None  # another run's
    wrong = Opener(bytes(32))
    assert wrong.open(first) is None and wrong.dropped == {"unauthenticated": 1}


@pytest.mark.parametrize("field, value", [("body", "99"), ("token", 8), ("n", 5),
                                          ("from", "evil"), ("kind", "trial"), ("mac", "")])
def test_any_change_to_a_sealed_message_fails_authentication(field, value):
    d = json.loads(Sealer(KEY, "beat", "sim").seal("1", 7))
    o = Opener(KEY)
    assert o.open(json.dumps(dict(d, **{field: value}))) is None
    assert o.dropped == {"unauthenticated": 1}


def test_junk_and_unsealed_messages_are_dropped_and_counted():
    o = Opener(KEY)
    for text in ("junk 1", "{}", "[1]", json.dumps({"kind": "x"}), "{" * 100000,
                 Sealer(None, "beat", "sim").seal("1", 7)):
        assert o.open(text) is None
    assert o.dropped == {"malformed": 5, "unauthenticated": 1}
    insecure = Opener(None)
    assert insecure.open(Sealer(None, "beat", "sim").seal("1", 7)).body == "1"
    assert insecure.open(Sealer(KEY, "beat", "sim").seal("1", 7)) is None  # a keyed one


def test_the_opener_keeps_a_bounded_book_of_senders():
    o = Opener(KEY)
    for j in range(auth.MAX_SENDERS + 50):
        assert o.open(Sealer(KEY, "join", f"n{j}").seal("{}", 1)) is not None
    assert len(o.last) == auth.MAX_SENDERS


def test_envelope_round_trip():
    e = Envelope("join", "abc", 5, 9, '{"x": 1}', "00" * 32)
    assert Envelope.from_json(e.to_json()) == e


# ------------------------------------------------------------------ the commands


@pytest.mark.parametrize("argv", [
    ["robots", "--ids", "1", "--domain-id", "5"],
    ["launch", "--robots", "3", "--remote-robots", "1-2", "--domain-id", "5"]])
def test_remote_robots_without_a_key_are_refused_with_how_to_make_one(argv, tmp_path):
    env = {k: v for k, v in os.environ.items() if k != ENV_KEY_FILE}
    r = subprocess.run(CLI + argv, capture_output=True, text=True, timeout=60, env=env)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "ei-forage keygen" in r.stderr and "--key-file" in r.stderr
    bad = tmp_path / "bad.key"
    bad.write_text("nope")
    r = subprocess.run(CLI + argv + ["--key-file", str(bad)], capture_output=True, text=True,
                       timeout=60, env=env)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr


def test_insecure_runs_without_a_key_and_says_so(ros_domain, monkeypatch):
    pytest.importorskip("rclpy")
    monkeypatch.delenv(ENV_KEY_FILE, raising=False)
    code, _, err = _done(_robots(ros_domain, "1", "--insecure", "--sim-timeout", "1"), 40)
    lines = err.strip().splitlines()
    assert code == 1 and len(lines) == 2, err  # no simulator: the warning, then the error
    assert "--insecure" in lines[0] and "not authenticated" in lines[0]
    assert "no simulator heard within 1 s" in lines[1]


def test_key_flags_without_remote_robots_are_refused():
    r = subprocess.run(CLI + ["launch", "--insecure"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--insecure needs --remote-robots" in r.stderr


# ------------------------------------------------------------------ a stranger, on one machine

TRIAL = ["--robots", "4", "--selector", "ei", "--seed", "5", "--duration", "20"]
# long enough that the robot hosts hear the stranger for seconds after discovering it: with
# TRIAL the joined hosts lived about a second, and a host that discovered the stranger late
# heard none of its junk (a flake, 3 runs in 7).  Robots on robot hosts run at about 24x
# real time here (2,000 ticks in 7.8-8.4 s, 2026-12-25), so 300 s keeps them about 12 s
# (600 s did 25-30 s, the suite's most expensive test)
LONG_TRIAL = [*TRIAL[:-1], "300"]


def _popen(argv: list[str], env: dict | None = None) -> subprocess.Popen:
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(env or os.environ, PYTHONUNBUFFERED="1"))


def _done(p: subprocess.Popen, timeout: float = 90) -> tuple[int, str, str]:
    try:
        out, err = p.communicate(timeout=timeout)
    finally:
        if p.poll() is None:
            p.kill()
            out, err = p.communicate()
    return p.returncode, out, err


def _stop(stranger: subprocess.Popen) -> str:
    """Ends the stranger (SIGTERM: it prints what it sent) and returns its output, for the
    failure messages."""
    stranger.terminate()
    code, out, err = _done(stranger, 10)
    return f"stranger (status {code}): {out.strip()} {err.strip()[-2000:]}"


def _robots(domain: int, ids: str, *extra: str, env: dict | None = None) -> subprocess.Popen:
    return _popen(CLI + ["robots", "--ids", ids, "--domain-id", str(domain), "--peers",
                         "127.0.0.1", *extra], env)


@pytest.fixture
def key_env(tmp_path, monkeypatch):
    path = write_key_file(tmp_path / "run.key")
    monkeypatch.setenv(ENV_KEY_FILE, str(path))
    return path


def test_junk_heartbeats_do_not_keep_a_robot_host_alive(ros_domain, key_env):
    """Today's main never exits here: any message on /trial/heartbeat was a sign of life."""
    pytest.importorskip("rclpy")
    stranger = _popen(STRANGER + ["25", "1"])
    try:
        time.sleep(2.0)
        t0 = time.monotonic()
        code, _, err = _done(_robots(ros_domain, "1", "--sim-timeout", "3"), 40)
        # bounded, one line; status 2 with the key's words once the stranger's forged
        # announcements were heard (they fail authentication as another key's would)
        assert code in (1, 2) and "no simulator heard within 3 s" in err, err
        assert err.count("\n") == 1 and (code == 2) == ("fail authentication" in err), err
        assert time.monotonic() - t0 < 25
    finally:
        _stop(stranger)


def _launch_for_hosts_2_3(domain: int, *extra: str, trial: list[str] = TRIAL
                          ) -> subprocess.Popen:
    """The trial's launcher, robots 2-3 expected from robot hosts on this machine."""
    return _popen(CLI + ["launch", *trial, "--remote-robots", "2-3", "--domain-id", str(domain),
                         "--peers", "127.0.0.1", "--join-timeout", "40", "--json", *extra])


def test_a_stranger_takes_no_ids_and_the_run_is_exact(ros_domain, key_env):
    """A stranger forges join requests for the remote robots (bare, as main took them,
    and sealed under another key), forges announcements and heartbeats and replays
    everything it hears: it takes no ids, what it sent is counted on both sides, and the
    run's --json is the headless one."""
    pytest.importorskip("rclpy")
    stranger = _popen(STRANGER + ["300", "2,3"])  # until _stop
    try:
        time.sleep(2.0)  # forging before anyone else is there
        sim = _launch_for_hosts_2_3(ros_domain, "-v", trial=LONG_TRIAL)
        time.sleep(3.0)  # the stranger replays the launcher's messages meanwhile
        hosts = [_robots(ros_domain, "2", "-v"), _robots(ros_domain, "3", "-v")]
        code, out, err = _done(sim)
        results = [_done(h, 30) for h in hosts]
    finally:
        said = _stop(stranger)
    assert code == 0, err
    assert out == headless_json(LONG_TRIAL)
    assert "evil:1" not in err.replace("claiming to be robot host evil:1", "")
    assert "joined with robots 2" in err and "joined with robots 3" in err
    warning = next((line for line in err.splitlines() if "malformed messages dropped" in line),
                   None)
    assert warning is not None, (err, said)
    for why in ("unauthenticated", "malformed"):
        assert f"/trial/join ({why})" in warning, (warning, said)
    replays = ["/trial/join (replayed)" in warning]
    for rc, _, herr in results:
        assert rc == 0, herr
        assert "the trial is over" in herr
        drops = host_drops_line(herr)
        assert "unauthenticated" in drops and "malformed" in drops, (herr, said)
        replays.append("replayed" in drops)
    assert any(replays), ("no replay was counted anywhere", said)  # it replays every second


def test_a_strangers_forged_announcements_do_not_end_a_robot_host_waiting_for_the_simulator(
        ros_domain, key_env):
    """Main of 2026-12-20: a robot host that, for 5 s, heard only announcements failing
    authentication exited 2 ("another key"), so a stranger forging announcements before
    the simulator was up (or while it compiled its kernels) ended every robot host.  Now
    the host waits its --sim-timeout for one that verifies, joins the simulator that comes
    late, and the run is exact."""
    pytest.importorskip("rclpy")
    stranger = _popen(STRANGER + ["90", "2,3"])
    try:
        time.sleep(2.0)
        hosts = [_robots(ros_domain, "2", "-v"), _robots(ros_domain, "3", "-v")]
        time.sleep(9.0)  # the stranger's forgeries only, well past the old 5 s
        assert [h.poll() for h in hosts] == [None, None], [_done(h, 5)[2] for h in hosts]
        sim = _launch_for_hosts_2_3(ros_domain)
        code, out, err = _done(sim)
        results = [_done(h, 30) for h in hosts]
    finally:
        said = _stop(stranger)
    assert code == 0, (err, said)
    assert out == headless_json(TRIAL)
    for rc, _, herr in results:
        assert rc == 0 and "the trial is over" in herr, herr
        drops = host_drops_line(herr)
        assert "unauthenticated" in drops, (drops, said)


def test_a_wrong_key_is_one_line_and_exit_2_on_both_sides(ros_domain, key_env, tmp_path):
    pytest.importorskip("rclpy")
    other = write_key_file(tmp_path / "other.key")
    sim = _popen(CLI + ["launch", *TRIAL, "--remote-robots", "2-3", "--domain-id",
                        str(ros_domain), "--peers", "127.0.0.1", "--join-timeout", "12"])
    host = _robots(ros_domain, "2-3", "--key-file", str(other), "--sim-timeout", "10")
    hcode, _, herr = _done(host, 60)
    code, _, err = _done(sim, 60)
    assert hcode == 2 and herr.count("\n") == 1, herr
    assert "fail authentication" in herr and "--key-file" in herr
    assert code == 2, err
    last = err.strip().splitlines()[-1]
    assert "did not join" in last and "failed authentication" in last, err
