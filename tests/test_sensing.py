"""Each robot's local observation: the puck camera's cone and range, the robot sensor's
range all round, carried pucks unseen, displayed signals."""

import math

import numpy as np

from ei_msgs_py.records import Command
from ei_sim.world.sensing import Sensors

from support.helpers import empty_world, polar


def sense(world):
    return Sensors(world.cfg, world.n, world.m).observe(world)


def puck_world(*offsets_deg):
    w = empty_world(1, pucks=(len(offsets_deg), 0))
    w.place_robot(0, 2.5, 1.0, 0.0)
    for k, (r, deg) in enumerate(offsets_deg):
        dx, dy = polar(r, deg)
        w.place_puck(k, 2.5 + dx, 1.0 + dy)
    return w


def test_puck_cone_and_range():
    # vision: 1.4 m, 100 deg field of view (+-50 deg)
    w = puck_world((1.0, 0), (1.3, 45), (1.0, 55), (1.5, 0), (0.5, 180), (1.0, -45))
    seen = sense(w).puck_mask[0]
    assert seen.tolist() == [True, True, False, False, False, True]


def test_puck_offsets_are_world_frame():
    w = puck_world((1.0, 30))
    obs = sense(w)
    assert np.allclose(obs.puck_offset[0, 0], polar(1.0, 30))


def test_robots_sensed_all_round_within_range():
    w = empty_world(4)
    w.place_robot(0, 2.5, 2.5, 0.0)
    w.place_robot(1, 2.5 - 0.9, 2.5, 0.0)  # behind, in range
    w.place_robot(2, 2.5, 2.5 + 0.7, 0.0)  # beside
    w.place_robot(3, 2.5 + 1.2, 2.5, 0.0)  # ahead, out of range
    obs = sense(w)
    assert obs.robot_mask[0].tolist() == [False, True, True, False]
    assert obs.robot_ids[0].tolist() == [0, 1, 2, 3]


def test_carried_pucks_are_not_seen():
    w = puck_world((0.3, 0))
    cmd = Command.zeros(1)
    cmd.grasp[:] = True
    w.step(cmd)
    assert w.carrying[0] == 0
    obs = sense(w)
    assert not obs.puck_mask.any() and obs.carrying[0]


def test_displayed_signal_and_velocity_of_others():
    w = empty_world(2)
    w.place_robot(0, 2.0, 2.0, 0.0)
    w.place_robot(1, 2.6, 2.0, math.pi / 2)
    cmd = Command.zeros(2)
    cmd.v[:] = 0.3
    cmd.signal[1] = 0.7
    w.step(cmd)
    obs = sense(w)
    assert obs.robot_signal[0, 1] == 0.7
    assert np.allclose(obs.robot_velocity[0, 1], (0.0, 0.3), atol=1e-6)
    assert np.allclose(obs.home[0], w.home - w.robot_pos[0])
