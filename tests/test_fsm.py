"""The foraging FSM's transitions, read from hand-written observations."""

import math


from ei_coordination.params import as_record
import pytest

from ei_coordination.config import RobotConfig, WorldConfig, world_config
from ei_coordination.fsm import Task, TaskParams, task_one

from support.helpers import observation, polar

P = TaskParams.from_config(WorldConfig(), RobotConfig())  # the default: the TeamBots world
SOLVER = world_config("solver")
P_SOLVER = TaskParams.from_config(SOLVER.world, SOLVER.robot)


def state_of(obs, wander=0.3, params=P):
    s, target, v, w, _, _ = task_one(obs.pose[0], obs.carrying[0], obs.home[0], obs.puck_offset[0],
                               obs.puck_mask[0], wander, as_record(params)[0])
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


def test_solver_world_slows_down_while_turning():
    _, _, v_ahead, _ = state_of(observation(pucks=[polar(1.0, 0)]), params=P_SOLVER)
    _, _, v_side, _ = state_of(observation(pucks=[polar(1.0, 45)]), params=P_SOLVER)
    assert v_ahead == pytest.approx(SOLVER.world.max_speed) and v_side < v_ahead


def test_teambots_drives_at_the_forage_speed_while_turning():
    """forage.java's base speed 0.4 x 0.508; the turn asked is the whole heading error
    in one period (the world turns at most max_turn_rate)."""
    for deg in (0.0, 45.0, 150.0):
        _, target, v, w = state_of(observation(pucks=[polar(1.0, deg)]))
        assert v == pytest.approx(0.4 * 0.508) and target == pytest.approx(math.radians(deg))
        assert w == pytest.approx(math.radians(deg) / WorldConfig().dt)


def test_teambots_slows_linearly_within_0_4_m_of_the_puck():
    _, _, v, _ = state_of(observation(pucks=[polar(0.3, 60)]))
    assert v == pytest.approx(0.2032 * 0.3 / 0.4)
    _, _, v, _ = state_of(observation(pucks=[polar(0.41, 60)]))
    assert v == pytest.approx(0.2032)


def test_teambots_grasps_a_puck_near_the_capture_point_r_ahead():
    R = WorldConfig().robot_radius
    assert state_of(observation(pucks=[(R + 0.05, 0.0)]))[0] == Task.GRASP
    assert state_of(observation(pucks=[(R, 0.059)]))[0] == Task.GRASP
    assert state_of(observation(pucks=[(R + 0.07, 0.0)]))[0] == Task.APPROACH
    assert state_of(observation(pucks=[(R, 0.061)]))[0] == Task.APPROACH


def test_teambots_ignores_pucks_within_0_75_m_of_home():
    pose = (2.5 - 1.5, 2.5, 0.0)  # home is 1.5 m ahead; a puck 0.74 m short of it is ignored
    assert state_of(observation(pose=pose, pucks=[(1.5 - 0.74, 0.0)]))[0] == Task.SEARCH
    assert state_of(observation(pose=pose, pucks=[(1.5 - 0.76, 0.0)]))[0] == Task.APPROACH


def test_teambots_drops_within_0_4_m_of_home():
    assert state_of(observation(pose=(2.5 - 0.39, 2.5, 0.0), carrying=True))[0] == Task.DROP
    assert state_of(observation(pose=(2.5 - 0.41, 2.5, 0.0), carrying=True))[0] == Task.CARRY
