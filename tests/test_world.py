"""The pymunk world: arena, robots as unicycles, pucks, gripper, home, fuel."""

import math

import numpy as np
import pytest

from ei_coordination.config import ConfigError
from ei_msgs_py.records import Command, Method
from ei_sim.world.solver import PuckState

from support.helpers import empty_world


def drive(world, v=0.0, w=0.0, grasp=False, drop=False, method=-1, ticks=1):
    n = world.n
    for _ in range(ticks):
        cmd = Command.zeros(n)
        cmd.v[:], cmd.w[:], cmd.grasp[:], cmd.drop[:], cmd.method[:] = v, w, grasp, drop, method
        world.step(cmd)


def test_start_poses_inside_the_arena_and_apart():
    w = empty_world(39, pucks=(20, 20), seed=3)
    c = w.cfg
    r = c.robot_radius
    assert np.all(w.robot_pos > r) and np.all(w.robot_pos < c.arena_size - r)
    d = np.hypot(*(w.robot_pos[:, None, :] - w.robot_pos[None, :, :]).transpose(2, 0, 1))
    assert d[~np.eye(39, dtype=bool)].min() >= 2 * r
    home_d = np.hypot(*(w.puck_pos - w.home).T)
    assert home_d.min() > c.home_radius
    assert w.puck_moving.sum() == 20 and (~w.puck_moving).sum() == 20


def test_too_many_robots_is_a_config_error():
    # 81 fit on the start lattice when random placement jams (issue 32); 82 do not
    empty_world(81)
    with pytest.raises(ConfigError, match="at most 81"):
        empty_world(82)


def test_unicycle_speed_and_turn_limits():
    w = empty_world(1)
    w.place_robot(0, 1.0, 2.5, 0.0)
    drive(w, v=10.0, ticks=2)  # asks far more than the motor gives; the drive has inertia
    x = w.robot_pos[0, 0]
    drive(w, v=10.0, ticks=10)
    assert w.robot_pos[0, 0] - x == pytest.approx(10 * w.cfg.dt * w.cfg.max_speed, rel=1e-6)
    drive(w, w=10.0, ticks=4)
    assert w.robot_theta[0] == pytest.approx(4 * w.cfg.dt * w.cfg.max_turn_rate, rel=1e-6)


def test_walls_stop_robots():
    w = empty_world(1)
    w.place_robot(0, 4.5, 2.5, 0.0)
    drive(w, v=0.5, ticks=50)
    assert w.robot_pos[0, 0] <= w.cfg.arena_size - w.cfg.robot_radius + 0.02


def test_robots_collide():
    w = empty_world(2)
    w.place_robot(0, 2.0, 1.0, 0.0)
    w.place_robot(1, 3.0, 1.0, math.pi)
    drive(w, v=0.5, ticks=30)
    gap = np.hypot(*(w.robot_pos[0] - w.robot_pos[1]))
    assert gap >= 2 * w.cfg.robot_radius - 0.02


def test_moving_pucks_walk_and_stationary_ones_stay():
    w = empty_world(1, pucks=(5, 5), seed=1)
    before = w.puck_pos.copy()
    drive(w, ticks=50)
    moved = np.hypot(*(w.puck_pos - before).T)
    assert np.all(moved[:5] < 1e-9)
    assert np.all(moved[5:] > 0.05)


def test_gripper_takes_a_puck_ahead_only():
    w = empty_world(1, pucks=(2, 0))
    w.place_robot(0, 1.0, 1.0, 0.0)
    w.place_puck(0, 1.0 - 0.3, 1.0)  # behind
    w.place_puck(1, 1.0 + 0.3, 1.0)  # ahead, within 0.35 m
    drive(w, grasp=True)
    assert w.carrying[0] == 1
    assert w.puck_state[1] == PuckState.CARRIED and w.puck_state[0] == PuckState.FREE


def test_gripper_range():
    w = empty_world(1, pucks=(1, 0))
    w.place_robot(0, 1.0, 1.0, 0.0)
    w.place_puck(0, 1.0 + 0.45, 1.0)
    drive(w, grasp=True)
    assert w.carrying[0] == -1


def test_drop_in_home_delivers_and_the_puck_leaves():
    w = empty_world(1, pucks=(1, 0))
    w.place_robot(0, 1.0, 1.0, 0.0)
    w.place_puck(0, 1.3, 1.0)
    drive(w, grasp=True)
    drive(w, drop=True)  # outside home: the puck lies where the robot is
    assert w.carrying[0] == -1 and w.puck_state[0] == PuckState.FREE and w.delivered == 0
    assert np.hypot(*(w.puck_pos[0] - w.robot_pos[0])) < 0.1
    w.place_robot(0, w.puck_pos[0, 0] - 0.2, w.puck_pos[0, 1], 0.0)
    drive(w, grasp=True)
    w.place_robot(0, 2.5, 2.5, 0.0)
    drive(w, drop=True)
    assert w.delivered == 1 and w.puck_state[0] == PuckState.DELIVERED
    assert w.deliveries[0].robot == 0


def test_fuel_burns_under_known_costs_and_an_empty_robot_stops():
    w = empty_world(1, cost="known")
    w.place_robot(0, 1.0, 2.5, 0.0)
    cap = w.fuel[0]
    drive(w, v=0.5, method=int(Method.REPEL), ticks=10)
    expected = 10 * w.cfg.dt * (w.cost.motion_rate * 0.5 + w.cost.repel_rate)
    assert cap - w.fuel[0] == pytest.approx(expected)
    w.fuel[0] = 1e-6
    drive(w, v=0.5, ticks=2)
    x = w.robot_pos[0, 0]
    drive(w, v=0.5, ticks=5)
    assert w.fuel[0] == 0.0 and not w.alive[0]
    assert w.robot_pos[0, 0] == pytest.approx(x)


def test_unknown_costs_burn_more_than_nominal():
    known, unknown = empty_world(1, cost="known"), empty_world(1, cost="unknown")
    for w in (known, unknown):
        drive(w, method=int(Method.AGGRESSION), ticks=10)
    spent_k = known.cost.fuel_capacity - known.fuel[0]
    spent_u = unknown.cost.fuel_capacity - unknown.fuel[0]
    assert spent_u == pytest.approx(unknown.cost.unknown_multiplier * spent_k)


def test_no_costs_no_fuel_use():
    w = empty_world(1, cost="none")
    drive(w, v=0.5, method=int(Method.REPEL), ticks=10)
    assert w.fuel[0] == w.cost.fuel_capacity and w.fuel_spent.sum() == 0.0


def test_moving_pucks_stay_inside_the_walls():
    w = empty_world(1, pucks=(0, 20), seed=5, puck_speed=0.5)
    lo, hi = w.cfg.puck_radius, w.cfg.arena_size - w.cfg.puck_radius
    for _ in range(400):
        drive(w)
        assert np.all((w.puck_pos >= lo - 1e-9) & (w.puck_pos <= hi + 1e-9))
