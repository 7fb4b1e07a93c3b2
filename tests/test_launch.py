"""``ei-forage launch`` across processes: equivalence with ``ei-forage sim``, bad input,
Ctrl-C, a killed launcher, a killed robot process, and no orphan processes ever.

Every launch gets a token in EI_LAUNCH_ID, which the launcher passes to its children:
scanning /proc for it finds any process a run left behind.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

from ei_msgs_py import topics  # noqa: E402
from ei_msgs_py.bag import open_bag  # noqa: E402
from ei_sim.ros.run_bag import partial_path  # noqa: E402

CLI = [sys.executable, "-m", "ei_sim.cli.main"]


def _env(token: str) -> dict[str, str]:
    env = dict(os.environ, EI_LAUNCH_ID=token, PYTHONUNBUFFERED="1")
    env.pop("ROS_DOMAIN_ID", None)  # the launcher picks its own
    return env


def _pids_with(token: str) -> list[int]:
    """Live processes whose environment carries the token (the launcher's children)."""
    needle = f"EI_LAUNCH_ID={token}".encode()
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit() or int(d.name) == os.getpid():
            continue
        try:
            if needle in (d / "environ").read_bytes().split(b"\0"):
                state = (d / "stat").read_text().rsplit(")", 1)[1].split()[0]
                if state != "Z":
                    out.append(int(d.name))
        except OSError:
            pass
    return out


def _wait_gone(token: str, timeout: float = 10.0) -> list[int]:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        left = _pids_with(token)
        if not left:
            return []
        time.sleep(0.2)
    return _pids_with(token)


def _launch(args: list[str], token: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(CLI + ["launch"] + args, env=_env(token), capture_output=True,
                          text=True, timeout=timeout)


@pytest.fixture
def token(ros_domain):
    t = secrets.token_hex(6)
    yield t
    for pid in _pids_with(t):  # never leave anything behind, even when a test failed
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


# how long a test waits for "graph up": two attempts of the launcher's 60 s graph timeout
# (it starts over once in another domain when its graph does not come up) and their start-up
UP_S = 150

TRIAL = ["--robots", "3", "--selector", "ei", "--duration", "30", "--seed", "5"]


def test_launch_across_processes_equals_sim_and_records(token, tmp_path):
    bag = tmp_path / "run.mcap"
    out = _launch(TRIAL + ["--processes", "2", "--json", "--record", str(bag)], token)
    assert out.returncode == 0, out.stderr
    sim = subprocess.run(CLI + ["sim"] + TRIAL + ["--json"], capture_output=True, text=True,
                         timeout=120)
    assert sim.returncode == 0, sim.stderr
    assert out.stdout == sim.stdout  # the same JSON text, byte for byte
    assert _wait_gone(token) == []
    reader = open_bag(bag)
    assert reader.indexed and not reader.truncated
    counts = {t: c for t, (_, c) in reader.topics().items()}
    assert counts[topics.CLOCK] == 301 and counts[topics.SUMMARY] == 1
    assert all(counts[topics.command(i)] == 300 for i in range(3))


def test_solver_world_launch_equals_its_sim(token):
    """The world model travels with the config into every node: a lockstep run of the
    solver world prints exactly what `ei-forage sim --world solver` prints."""
    trial = ["--world", "solver", "--robots", "3", "--selector", "rnd", "--duration", "15",
             "--seed", "2", "--json"]
    out = _launch(trial + ["--processes", "1"], token)
    assert out.returncode == 0, out.stderr
    sim = subprocess.run(CLI + ["sim"] + trial, capture_output=True, text=True, timeout=120)
    assert sim.returncode == 0, sim.stderr
    assert out.stdout == sim.stdout
    other = subprocess.run(CLI + ["sim"] + trial[2:], capture_output=True, text=True, timeout=120)
    assert other.stdout != sim.stdout  # the TeamBots world is another world
    assert _wait_gone(token) == []


def test_every_robot_in_the_simulators_process_equals_sim(token):
    """``--sim-robots N``: no robot container at all, the whole graph in the launcher's
    process (messages by Fast DDS's intra-process delivery), the same trial."""
    trial = ["--robots", "4", "--selector", "ei", "--duration", "20", "--seed", "3", "--json"]
    out = _launch(trial + ["--sim-robots", "4", "--verbose"], token)
    assert out.returncode == 0, out.stderr
    assert "started 0 processes" in out.stderr and "4 robot nodes in this one" in out.stderr
    sim = subprocess.run(CLI + ["sim"] + trial, capture_output=True, text=True, timeout=120)
    assert out.stdout == sim.stdout
    assert _wait_gone(token) == []


@pytest.mark.alone  # compares /dev/shm before and after its run
def test_launch_text_summary_and_one_process(token):
    from ei_ros.dds import fastdds_segments

    before = fastdds_segments()
    out = _launch(["--robots", "2", "--selector", "rnd", "--duration", "10", "--processes", "1",
                   "--no-robot-clock", "--executor", "single"], token)
    assert out.returncode == 0, out.stderr
    assert "pucks delivered" in out.stdout and "ROS 2 graph: lockstep, 2 robots: 1 in the simulator's process, 1 in 1 robot process" in out.stdout
    assert _wait_gone(token) == []
    # a clean run leaves no Fast DDS file of its own in /dev/shm (this test process's own
    # participants, if any, are not the run's)
    assert fastdds_segments() - before == set()


def _bad(args: list[str], token: str) -> str:
    out = _launch(args, token, timeout=60)
    assert out.returncode == 2, (out.returncode, out.stderr)
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert "Traceback" not in out.stderr and out.stdout == ""
    assert _pids_with(token) == []
    return lines[0]


def test_bad_input_one_line_exit_2_nothing_left(token, tmp_path):
    assert "unknown selector 'bogus'" in _bad(["--robots", "3", "--selector", "bogus"], token)
    assert "--processes" in _bad(["--robots", "3", "--processes", "4"], token)
    assert "--processes" in _bad(["--robots", "3", "--processes", "0"], token)
    assert "--sim-robots" in _bad(["--robots", "3", "--sim-robots", "x"], token)
    assert "--sim-robots" in _bad(["--robots", "3", "--sim-robots", "-1"], token)
    assert "--sim-robots" in _bad(["--robots", "3", "--sim-robots", "4"], token)
    # every robot in the simulator's process leaves none for a container
    assert "--processes" in _bad(["--robots", "3", "--sim-robots", "3", "--processes", "1"], token)
    line = _bad(["--robots", "3", "--record", str(tmp_path / "nope" / "x.mcap")], token)
    assert "does not exist" in line
    (tmp_path / "file").write_text("")
    assert "not a directory" in _bad(["--record", str(tmp_path / "file" / "x.mcap")], token)
    assert "is a directory" in _bad(["--record", str(tmp_path)], token)
    if os.geteuid() == 0:  # root writes anywhere but in sysfs
        unwritable = "/sys/ei_forage_test.mcap"
    else:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o555)
        unwritable = str(ro / "x.mcap")
    assert "cannot record" in _bad(["--record", unwritable], token)
    assert not Path(unwritable).exists()
    assert "robots" in _bad(["--robots", "0"], token)
    assert "unrecognized arguments" in _bad(["--robots", "3", "--bogus-flag"], token)
    assert "invalid choice: 'sideways'" in _bad(["--record", str(tmp_path / "x.mcap"),
                                                 "--recorder", "sideways"], token)
    assert "leave no room" in _bad(["--robots", "300", "--density", "90"], token)


@pytest.mark.parametrize("module, params, expected", [
    ("ei_sim.ros.sim_node", ["selector:=bogus"], "sim_node: error: unknown selector 'bogus'"),
    ("ei_coordination.ros.robot_node", ["robots:=0"], "robot_node: error: "),
    ("ei_sim.ros.recorder_node", [], "recorder_node: error: recorder: parameter path"),
    ("ei_sim.ros.recorder_node", ["path:={missing}/x.mcap"],
     "recorder_node: error: cannot write bag: No such file or directory: {missing}/x.mcap"),
])
def test_standalone_nodes_bad_input_one_line_exit_2(ros_domain, tmp_path, module, params, expected):
    """The ``ros2 run`` entry points (``robot_node.serve``): an unusable config is one line
    on stderr and exit status 2, nothing else."""
    missing = str(tmp_path / "missing")
    args = [a.format(missing=missing) for p in params for a in ("-p", p)]
    r = subprocess.run([sys.executable, "-m", module, "--ros-args", *args], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2
    assert len(r.stderr.splitlines()) == 1 and r.stderr.startswith(expected.format(missing=missing))
    assert not Path(missing).exists()


class _Run:
    """A launcher running in the background, its stderr collected by a thread."""

    def __init__(self, args: list[str], token: str):
        self.p = subprocess.Popen(CLI + ["launch", "--verbose"] + args, env=_env(token),
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.err: list[str] = []
        self._t = threading.Thread(target=lambda: self.err.extend(self.p.stderr), daemon=True)
        self._t.start()

    def running(self) -> bool:
        return any("graph up" in line for line in self.err)

    def finish(self, timeout: float) -> tuple[str, str]:
        out = self.p.stdout.read() if self.p.stdout else ""
        self.p.wait(timeout)
        self._t.join(5)
        return out, "".join(self.err)

    def kill(self) -> None:
        if self.p.poll() is None:
            self.p.kill()
            self.p.wait(10)


def _wait_for(pred, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.1)
    return False


@contextlib.contextmanager
def _held(run: _Run):
    """The lockstep trial of ``run`` held still while the test acts on it: the launcher
    (the simulator's process, which steps the world) is stopped by SIGSTOP and goes on by
    SIGCONT, so a trial of a few seconds cannot end before the test has killed what it
    means to kill, however fast the machine.  Lockstep waits for every reply, so a pause
    changes nothing in the trial (its summary stays the headless one)."""
    run.p.send_signal(signal.SIGSTOP)
    try:
        time.sleep(0.2)  # what the launcher wrote before it stopped reaches run.err
        assert not any("trial done" in line for line in run.err), \
            "the trial ended before the test could act on it: " + "".join(run.err)
        yield
    finally:
        run.p.send_signal(signal.SIGCONT)


def _has_ticks(bag: Path) -> bool:
    """Whether the bag being written at its partial name already holds /clock messages
    (the writer ends a chunk every second of log time)."""
    try:
        return open_bag(partial_path(bag)).topics()[topics.CLOCK][1] > 0
    except Exception:  # not there yet, or mid-write: not yet
        return False


def _containers(token: str) -> list[int]:
    out = []
    for pid in _pids_with(token):
        try:
            if b"ei_sim.ros.container" in Path(f"/proc/{pid}/cmdline").read_bytes():
                out.append(pid)
        except OSError:
            pass
    return out


def test_ctrl_c_stops_everything_and_closes_the_bag(token, tmp_path):
    """... under its partial name: the finished bag of an earlier run is left as it was
    (issue 24: Ctrl-C on a recorded demo overwrote the previous good bag)."""
    bag = tmp_path / "int.mcap"
    bag.write_bytes(b"the bag of an earlier, finished run")
    run = _Run(["--robots", "3", "--duration", "600", "--realtime", "--record", str(bag), "--force"], token)
    try:
        assert _wait_for(run.running, UP_S), run.err
        time.sleep(1.5)  # a second of data at least
        assert len(_pids_with(token)) >= 3  # the launcher, the bag's writer, a robot container
        run.p.send_signal(signal.SIGINT)
        out, err = run.finish(30)
    finally:
        run.kill()
    assert run.p.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err, err
    assert _wait_gone(token) == [], err
    assert bag.read_bytes() == b"the bag of an earlier, finished run"
    assert f"its bag, cut short, is {partial_path(bag)}" in err, err
    reader = open_bag(partial_path(bag))
    assert reader.indexed and not reader.truncated, err  # closed properly, not cut
    assert reader.topics()[topics.CLOCK][1] > 0


def test_killed_launcher_leaves_no_orphans(token, tmp_path):
    bag = tmp_path / "kill.mcap"
    run = _Run(["--robots", "3", "--duration", "600", "--realtime", "--record", str(bag),
                "--recorder", "process"], token)
    try:
        assert _wait_for(run.running, UP_S), run.err
        time.sleep(1.5)
        run.kill()  # SIGKILL: no handler runs; the children get SIGTERM from the kernel
    finally:
        run.kill()
    assert _wait_gone(token, 15) == []
    reader = open_bag(partial_path(bag))  # the recorder closed it on its SIGTERM (cut: partial name)
    assert reader.indexed


def test_a_graph_that_does_not_come_up_starts_over_in_another_domain(token, tmp_path):
    """The first attempt's robot process is stopped (SIGSTOP) as soon as it exists, so its
    robots never join: after the graph timeout the launcher says why, stops that attempt's
    processes (the stopped one too) and runs the trial in another domain, with new ones."""
    bag = tmp_path / "again.mcap"
    run = _Run(["--robots", "3", "--processes", "1", "--sim-robots", "0", "--duration", "20",
                "--graph-timeout", "15", "--record", str(bag), "--json"], token)
    try:
        assert _wait_for(lambda: _containers(token), 30), run.err
        first = _containers(token)
        for pid in first:
            os.kill(pid, signal.SIGSTOP)
        out, err = run.finish(UP_S)
    finally:
        run.kill()
    assert run.p.returncode == 0, err
    assert "the graph did not come up within 15 s (observation topics matched 0/3" in err
    assert "; starting over in another domain" in err
    assert err.count("graph up") == 1, err  # said of the attempt that ran, only
    domains = [line.split()[2].rstrip(":") for line in err.splitlines() if ": started " in line]
    assert len(domains) == 2 and domains[0] != domains[1], err
    assert json.loads(out)["robots"] == 3
    assert open_bag(bag).indexed and not partial_path(bag).exists()
    assert not any(Path(f"/proc/{pid}").exists() for pid in first)
    assert _wait_gone(token) == []


def test_with_a_chosen_domain_a_graph_that_does_not_come_up_ends_the_run(token):
    """--domain-id: the user's domain, so no second attempt; exit 1, one line, nothing left."""
    from ei_ros.dds import pick_domain_id

    domain = pick_domain_id()
    run = _Run(["--robots", "2", "--processes", "1", "--sim-robots", "0", "--duration", "20",
                "--graph-timeout", "5", "--domain-id", str(domain)], token)
    try:
        assert _wait_for(lambda: _containers(token), 30), run.err
        for pid in _containers(token):
            os.kill(pid, signal.SIGSTOP)
        _, err = run.finish(60)
    finally:
        run.kill()
    assert run.p.returncode == 1, err
    errors = [line for line in err.splitlines() if line.startswith("ei-forage: error:")]
    assert errors == [f"ei-forage: error: ROS domain {domain}: the graph did not come up within "
                      "5 s (observation topics matched 0/2, command 0/2, telemetry 0/2)"], err
    assert "starting over" not in err and "graph up" not in err
    assert _wait_gone(token) == []


def test_a_killed_robot_process_is_declared_dead(token):
    # lockstep; one of three robot processes killed while the trial is held mid-run
    run = _Run(["--robots", "3", "--duration", "300", "--processes", "3", "--sim-robots", "0",
                "--dead-timeout", "1", "--json"], token)
    try:
        assert _wait_for(run.running, UP_S), run.err
        assert _wait_for(lambda: len(_containers(token)) == 3, 10), run.err
        with _held(run):
            os.kill(min(_containers(token)), signal.SIGKILL)
        out, err = run.finish(90)
    finally:
        run.kill()
    assert run.p.returncode == 0, err
    assert '"robots": 3' in out
    assert "exited" in err and "declared dead" in err
    assert _wait_gone(token) == []


def _kill_recorder(token: str) -> None:
    recorder = [pid for pid in _pids_with(token)
                if b"recorder_node" in Path(f"/proc/{pid}/cmdline").read_bytes()]
    assert len(recorder) == 1
    os.kill(recorder[0], signal.SIGKILL)


@pytest.mark.alone  # a real-time run: the sim clock against the wall clock
def test_a_killed_recorder_loses_at_most_about_a_second(token, tmp_path):
    bag = tmp_path / "cut.mcap"
    run = _Run(["--robots", "2", "--duration", "600", "--realtime", "--record", str(bag),
                "--recorder", "process"], token)
    try:
        assert _wait_for(run.running, UP_S), run.err
        t_up = time.monotonic()
        time.sleep(4.0)
        _kill_recorder(token)
        sim_s_at_kill = time.monotonic() - t_up  # realtime: sim time runs with the wall clock
        # the trial goes on without its recorder (issue 14): stop it by hand after a while
        assert _wait_for(lambda: any("recorder exited" in line for line in run.err), 10)
        time.sleep(1.0)
        assert run.p.poll() is None
        run.p.send_signal(signal.SIGINT)
        out, err = run.finish(60)
    finally:
        run.kill()
    assert run.p.returncode == 130 and "trial goes on unrecorded" in err, err
    assert _wait_gone(token) == []
    assert not bag.exists()  # a cut run's bag keeps its partial name
    reader = open_bag(partial_path(bag))
    assert reader.truncated  # no footer: it was killed
    first, last = reader.time_range_ns
    assert last / 1e9 >= sim_s_at_kill - 2.0, (last / 1e9, sim_s_at_kill, err)
    assert reader.topics()[topics.CLOCK][1] >= 10 * (sim_s_at_kill - 2.0)


def test_a_killed_recorder_does_not_stop_a_lockstep_trial(token, tmp_path):
    """The run finishes, prints exactly the headless summary and exits 3 (recording
    incomplete); the bag holds what was written before the recorder died."""
    bag = tmp_path / "part.mcap"
    trial = ["--robots", "3", "--selector", "rnd", "--duration", "400", "--seed", "2", "--json"]
    run = _Run(trial + ["--processes", "1", "--record", str(bag), "--recorder", "process"], token)
    try:
        assert _wait_for(run.running, UP_S), run.err
        assert _wait_for(lambda: _has_ticks(bag), 30), run.err  # some of the trial recorded
        with _held(run):
            _kill_recorder(token)
        out, err = run.finish(180)
    finally:
        run.kill()
    assert run.p.returncode == 3, err
    assert "recording incomplete" in err and "Traceback" not in err
    sim = subprocess.run(CLI + ["sim"] + trial, capture_output=True, text=True, timeout=120)
    assert out == sim.stdout
    assert _wait_gone(token) == []
    assert str(partial_path(bag)) in err
    reader = open_bag(partial_path(bag))
    assert reader.truncated and 0 < reader.time_range_ns[1] / 1e9 < 400


def _composed_writer(token: str) -> int:
    writer = [pid for pid in _pids_with(token)
              if b"ei_sim.ros.composed_recorder" in Path(f"/proc/{pid}/cmdline").read_bytes()]
    assert len(writer) == 1
    return writer[0]


def test_the_composed_writer_finishes_the_bag_of_a_killed_launcher(token, tmp_path):
    """``--recorder composed``: the bag's writer process reads the end of its pipe when the
    launcher dies, even by SIGKILL, and finishes the bag: complete and indexed."""
    bag = tmp_path / "killed.mcap"
    run = _Run(["--robots", "3", "--duration", "1200", "--record", str(bag), "--recorder",
                "composed"], token)
    try:
        assert _wait_for(run.running, UP_S), run.err
        assert _wait_for(lambda: _has_ticks(bag), 30), run.err  # some of the trial recorded
        with _held(run):
            _composed_writer(token)
            run.p.kill()  # SIGKILL (a stopped process dies of it too)
    finally:
        run.kill()
    assert _wait_gone(token, 15) == []
    assert not bag.exists()  # the run did not finish: the bag keeps its partial name
    reader = open_bag(partial_path(bag))
    assert reader.indexed and not reader.truncated
    counts = {t: n for t, (_, n) in reader.topics().items()}
    assert counts[topics.CLOCK] > 10 and counts.get(topics.SUMMARY, 0) == 0  # cut mid-run


def test_a_killed_composed_writer_does_not_stop_a_lockstep_trial(token, tmp_path):
    """The run finishes with the headless summary and exits 3 (recording incomplete)."""
    bag = tmp_path / "part.mcap"
    trial = ["--robots", "3", "--selector", "rnd", "--duration", "400", "--seed", "2", "--json"]
    run = _Run(trial + ["--record", str(bag), "--recorder", "composed"], token)
    try:
        assert _wait_for(run.running, UP_S), run.err
        assert _wait_for(lambda: _has_ticks(bag), 30), run.err  # some of the trial recorded
        with _held(run):
            os.kill(_composed_writer(token), signal.SIGKILL)
        out, err = run.finish(180)
    finally:
        run.kill()
    assert run.p.returncode == 3, err
    assert "bag writer" in err and "recording incomplete" in err and "Traceback" not in err, err
    sim = subprocess.run(CLI + ["sim"] + trial, capture_output=True, text=True, timeout=120)
    assert out == sim.stdout
    assert _wait_gone(token) == []
    assert open_bag(partial_path(bag)).truncated


def test_two_runs_in_one_domain_are_refused(token):
    from ei_ros.dds import pick_domain_id

    domain = str(pick_domain_id())
    args = CLI + ["launch", "--robots", "2", "--duration", "30", "--domain-id", domain]
    runs = [subprocess.Popen(args, env=_env(token), stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True) for _ in range(2)]
    try:
        results = [r.communicate(timeout=90) for r in runs]
    finally:
        for r in runs:
            if r.poll() is None:
                r.kill()
    for r, (out, err) in zip(runs, results):
        assert r.returncode in (0, 1), err
    refused = [r.returncode == 1 and "ROS domain" in err and "each run needs a domain" in err
               for r, (_, err) in zip(runs, results)]
    if not any(refused):
        # both finished before either discovered the other: then neither was disturbed,
        # and both report the headless run's events
        digest = json.loads(subprocess.run(
            CLI + ["sim", "--robots", "2", "--duration", "30", "--json"], env=_env(token),
            capture_output=True, text=True, check=True).stdout)["events_digest"]
        assert all(f"events digest: {digest[:16]}" in out for out, _ in results), results
    assert _wait_gone(token) == []


@pytest.mark.alone  # compares /dev/shm before and after its runs
def test_the_next_launch_removes_what_a_killed_one_left_in_dev_shm(token, tmp_path):
    from ei_ros.dds import _open_shm_files, fastdds_segments

    before = fastdds_segments()
    run = _Run(["--robots", "3", "--duration", "600", "--realtime"], token)
    try:
        assert _wait_for(run.running, UP_S), run.err
        time.sleep(1.5)
        run.kill()  # SIGKILL: the launcher cleans nothing
    finally:
        run.kill()
    assert _wait_gone(token, 15) == []
    stale = (fastdds_segments() - before) - _open_shm_files()
    assert stale, "a killed launcher is expected to leave Fast DDS files"
    r = _launch(TRIAL, token)
    assert r.returncode == 0, r.stderr
    # what the killed launcher left and no live process holds: another ROS run on the
    # machine may open a segment of the same name (a port's) meanwhile, which is not stale
    left = (stale & fastdds_segments()) - _open_shm_files()
    assert not left, sorted(left)


def test_remove_stale_segments_keeps_files_in_use():
    from ei_ros.dds import remove_stale_segments

    held, stale = (Path(f"/dev/shm/fastdds_test_{os.getpid()}_{k}") for k in ("held", "stale"))
    held.write_bytes(b"x")
    stale.write_bytes(b"x")
    try:
        with open(held, "rb"):  # open in this live process: in use
            removed = remove_stale_segments()
            assert stale.name in removed and held.name not in removed
            assert held.exists() and not stale.exists()
    finally:
        held.unlink(missing_ok=True)
        stale.unlink(missing_ok=True)


_FAST_DDS_ERROR = """
import rclpy
rclpy.init()
try:
    rclpy.create_node("x")  # domain 240: Fast DDS logs "Calculated port number is too high"
except Exception:
    pass
"""


@pytest.mark.parametrize("ours", [True, False])
def test_fast_dds_logs_to_ros_log_dir_not_to_stderr(tmp_path, ours):
    """A process of our runs (isolated_env's environment) has Fast DDS's own errors in
    ROS 2's log directory, fastdds.log, and none on its stderr, where our commands print
    their one line; without our profile the same error is on stderr (Fast DDS's default:
    what one of four robot hosts started at once printed before its refusal)."""
    from ei_ros.dds import isolated_env

    base = dict(os.environ, ROS_LOG_DIR=str(tmp_path))
    base.pop("FASTDDS_DEFAULT_PROFILES_FILE", None)
    env = isolated_env(240, base) if ours else dict(base, ROS_DOMAIN_ID="240")
    r = subprocess.run([sys.executable, "-c", _FAST_DDS_ERROR], env=env, capture_output=True,
                       text=True, timeout=60)
    log = tmp_path / "fastdds.log"
    words = "Calculated port number is too high"
    if ours:
        assert words not in r.stderr and "Error]" not in r.stderr, r.stderr
        assert words in log.read_text()
    else:
        assert words in r.stderr
        assert not log.exists()


def test_the_composed_recorder_writes_the_recorder_process_bag(token, tmp_path):
    """``--recorder composed`` (the bag written in the simulator's process from what its
    node sends and gets): the same topics, counts, log times and messages as the bag of
    the recorder process for the same lockstep trial.  Two runs differ only in their run
    token (robots' messages carry it) and the bag's own file name."""
    from ei_msgs_py import codecs

    bags = {}
    for rec in ("process", "composed"):
        bags[rec] = tmp_path / f"{rec}.mcap"
        out = _launch(TRIAL + ["--json", "--record", str(bags[rec]), "--recorder", rec], token)
        assert out.returncode == 0, out.stderr
        bags[rec + "_json"] = out.stdout
    assert bags["process_json"] == bags["composed_json"]

    def content(path):
        out = {}
        for m in open_bag(path).iter_messages():
            if m.topic.endswith("/command"):
                c = codecs.decode_command(m.data)
                v = (c.stamp_ns, c.v, c.w, c.grasp, c.drop, c.signal, c.method)
            elif m.topic.endswith("/observation"):
                o, final = codecs.decode_observation(m.data)
                v = (o.tick, final, o.pose.tobytes(), o.puck_offset.tobytes(), o.robot_offset.tobytes())
            elif m.topic.endswith("/telemetry"):
                t = codecs.decode_telemetry(m.data)
                v = (t.tick, t.total, [(e.index, e.start_tick, int(e.method)) for e in t.events])
            else:
                v = bytes(m.data)
            out.setdefault(m.topic, []).append((m.log_time_ns, v))
        return out

    a, b = content(bags["process"]), content(bags["composed"])
    assert sorted(a) == sorted(b) and len(a[topics.CLOCK]) == 301
    for topic in a:
        assert a[topic] == b[topic], topic
    assert _wait_gone(token) == []
