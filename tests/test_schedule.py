"""The simulator's tick schedule as a pure state machine, driven without DDS: a fake
driver records what it is asked to do, and time is a number."""

from __future__ import annotations

import pytest

from ei_sim.world.schedule import Phase, TickSchedule


class FakeDriver:
    def __init__(self):
        self.tick = 0
        self.log: list[tuple] = []

    def step(self) -> int:
        self.tick += 1
        self.log.append(("step", self.tick))
        return self.tick

    def publish(self, final, live):
        self.log.append(("publish", self.tick, final, tuple(live)))

    def declare_dead(self, robot):
        self.log.append(("dead", robot))

    def complete(self):
        self.log.append(("complete",))

    def warn(self, message):
        self.log.append(("warn", message))

    def failed(self, message):
        self.log.append(("failed", message))

    def start_realtime(self):
        self.log.append(("realtime",))

    def stop_realtime(self):
        self.log.append(("stop",))

    def kinds(self):
        return [e[0] for e in self.log]


def schedule(robots=3, ticks=3, lockstep=True, record_window=0):
    d = FakeDriver()
    return TickSchedule(robots=robots, ticks=ticks, lockstep=lockstep, driver=d, dead_timeout_s=1.0,
                        final_timeout_s=2.0, graph_timeout_s=5.0, record_window=record_window,
                        created=0.0), d


def test_lockstep_steps_when_the_last_robot_answers_and_finishes_on_final_telemetry():
    s, d = schedule()
    s.watch(0.1, graph_up=False)
    assert s.phase is Phase.WAITING and d.log == []
    s.watch(0.2, graph_up=True)
    assert s.phase is Phase.RUNNING and d.log == [("publish", 0, False, (0, 1, 2))]
    for tick in range(3):
        for i in (2, 0):
            assert s.accepts_command(i)
            s.answered(i, 0.3)
        assert d.kinds().count("step") == tick  # robot 1 has not answered yet
        s.answered(1, 0.3)
    assert d.log[-1] == ("publish", 3, True, (0, 1, 2)) and s.phase is Phase.FINISHING
    assert not s.accepts_command(0)
    s.final_received(0)
    s.final_received(2)
    assert s.phase is Phase.FINISHING
    s.final_received(1)
    assert s.phase is Phase.DONE and d.log[-1] == ("complete",) and s.finished


def test_a_silent_robot_is_declared_dead_and_the_world_steps_without_it():
    s, d = schedule()
    s.watch(0.0, graph_up=True)
    s.answered(0, 0.1)
    s.answered(2, 0.1)
    s.watch(0.9)
    assert ("dead", 1) not in d.log  # within the dead timeout
    s.watch(1.5)
    assert ("dead", 1) in d.log and s.dead == {1}
    assert d.log[-1] == ("publish", 1, False, (0, 2))  # tick 1 goes to the live robots only
    assert not s.accepts_command(1)


def test_a_stalled_watch_judges_no_robot():
    """The simulator's own process stalled past the dead timeout: the robots it hosts
    could not answer; they are judged at the next watch, not at this one."""
    s, d = schedule()
    s.watch(0.0, graph_up=True)
    s.answered(0, 0.1)
    s.watch(3.0, stalled=True)
    assert s.dead == set() and s.pending == {1, 2}
    s.answered(2, 3.01)  # the answer that waited behind the stalled watch
    s.watch(3.05)
    assert s.dead == {1}


def test_when_every_robot_is_dead_the_trial_runs_to_its_end_on_the_watchdog():
    s, d = schedule(robots=1, ticks=4)
    s.watch(0.0, graph_up=True)
    s.watch(2.0)  # robot 0 never answers: dead, and then nothing holds the world back
    assert s.dead == {0} and d.kinds().count("step") == 4 and s.phase is Phase.DONE
    assert ("publish", 4, True, ()) in d.log  # the final observation, to nobody


def test_missing_final_telemetry_ends_the_trial_after_the_final_timeout():
    s, d = schedule(robots=2, ticks=1)
    s.watch(0.0, graph_up=True)
    s.answered(0, 0.1)
    s.answered(1, 0.1)
    s.final_received(0)
    s.watch(1.0)
    assert s.phase is Phase.FINISHING
    s.watch(2.5)
    assert s.phase is Phase.DONE and s.missing_final == {1}
    assert [e[0] for e in d.log[-2:]] == ["warn", "complete"]


def test_realtime_steps_on_its_timer_only():
    s, d = schedule(lockstep=False, ticks=2)
    s.watch(0.0, graph_up=True)
    assert d.log[-1] == ("realtime",)
    s.answered(0, 0.1)  # a command is taken, but nothing waits for it
    assert d.kinds().count("step") == 0
    s.realtime_step(0.1)
    s.realtime_step(0.2)
    assert d.kinds()[-3:] == ["step", "stop", "publish"] and s.phase is Phase.FINISHING


def test_the_recorder_paces_lockstep_and_is_given_up_on_after_the_dead_timeout():
    s, d = schedule(robots=1, ticks=10, record_window=2)
    s.watch(0.0, graph_up=True)
    for _ in range(3):
        s.answered(0, 0.0)
    assert s.throttled_since == 0.0 and d.log[-1] == ("step", 3)  # 3 > -1 + 2: wait
    s.recorder_progress(1, 0.5)  # written up to tick 1: 3 - 2 = 1, caught up
    assert s.throttled_since is None and d.log[-1] == ("publish", 3, False, (0,))
    assert s.throttled_s == pytest.approx(0.5)
    s.answered(0, 0.6)
    assert s.throttled_since == 0.6
    s.watch(1.7)  # no progress for longer than the dead timeout: on without it
    assert s.record_window == 0 and d.kinds()[-2:] == ["warn", "publish"]


def test_another_run_in_the_domain_fails_the_run_before_and_after_start():
    s, d = schedule()
    s.watch(0.0, other_graph="2 ei_sim nodes publishing /robot_0/observation", graph_up=True)
    assert s.phase is Phase.FAILED and s.collision and "shares this ROS domain" in s.error
    s, d = schedule()
    s.watch(0.0, graph_up=True)
    s.watch(0.1, other_graph="2 robot_0 nodes publishing /robot_0/command")
    assert s.phase is Phase.FAILED and s.collision and "appeared" in s.error
    assert not s.never_up
    assert d.log[-1][0] == "failed"


def test_a_graph_that_never_comes_up_fails_after_its_timeout():
    s, d = schedule()
    s.watch(4.9, graph_status="command 2/3")
    assert s.phase is Phase.WAITING
    s.watch(5.1, graph_status="command 2/3")
    assert s.phase is Phase.FAILED and not s.collision and "(command 2/3)" in s.error
    assert s.never_up
