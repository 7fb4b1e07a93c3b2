"""The foraging FSM's transitions, read from hand-written observations."""

import math


from ei_coordination.params import as_record
import pytest

from ei_coordination.config import RobotConfig, WorldConfig
from ei_coordination.fsm import Task, TaskParams, task_one

from helpers import observation, polar

P = TaskParams.from_config(WorldConfig(), RobotConfig())


def state_of(obs, wander=0.3):
    s, target, v, w = task_one(obs.pose[0], obs.carrying[0], obs.home[0], obs.puck_offset[0],
                               obs.puck_mask[0], wander, as_record(P)[0])
    return Task(s), target, v, w


def test_search_follows_the_wander_heading():
    s, target, v, w = state_of(observation(), wander=0.3)
    assert s == Task.SEARCH and target == pytest.approx(0.3)
    assert w > 0  # turning toward it


def test_approach_the_nearest_visible_puck():
    s, target, _, _ = state_of(observation(pucks=[polar(1.2, 20), polar(0.8, -30)]))
    assert s == Task.APPROACH and target == pytest.approx(math.radians(-30))


def test_grasp_when_the_puck_is_in_the_gripper():
    assert state_of(observation(pucks=[polar(0.3, 5)]))[0] == Task.GRASP
    # close but beside the robot: approach (turn to it) first
    assert state_of(observation(pucks=[polar(0.3, 60)]))[0] == Task.APPROACH


def test_pucks_inside_home_are_ignored():
    obs = observation(pose=(2.5 - 0.9, 2.5, 0.0), pucks=[(0.9, 0.1)])
    assert state_of(obs)[0] == Task.SEARCH


def test_carry_home_then_drop_inside():
    s, target, _, _ = state_of(observation(pose=(1.0, 1.0, 0.0), carrying=True))
    assert s == Task.CARRY and target == pytest.approx(math.atan2(1.5, 1.5))
    assert state_of(observation(pose=(2.6, 2.5, 0.0), carrying=True))[0] == Task.DROP


def test_slow_down_while_turning():
    _, _, v_ahead, _ = state_of(observation(pucks=[polar(1.0, 0)]))
    _, _, v_side, _ = state_of(observation(pucks=[polar(1.0, 45)]))
    assert v_ahead == pytest.approx(WorldConfig().max_speed) and v_side < v_ahead
