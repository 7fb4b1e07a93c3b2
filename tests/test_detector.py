"""The conflict detector: the nearest robot on a collision course, from the observation."""

import numpy as np

from ei_coordination.params import as_record

from ei_coordination.config import world_config
from ei_coordination.detector import DetectParams, detect_one

from support.helpers import observation, polar

P = DetectParams.from_config(world_config("direct").robot)  # 0.75 m, within 180 deg ahead


def detect(robots, theta=0.0):
    obs = observation(pose=(2.0, 2.0, theta), robots=robots)
    return detect_one(obs.pose[0], obs.robot_offset[0], obs.robot_mask[0], obs.robot_ids[0],
                      as_record(P)[0])


def test_robot_ahead_within_range_is_a_conflict():
    pending, other, ox, oy = detect([(7, *polar(0.6, 10), 0.0)])
    assert pending and other == 7 and np.allclose((ox, oy), polar(0.6, 10))


def test_robot_behind_or_far_is_not():
    assert not detect([(1, *polar(0.6, 180), 0.0)])[0]
    assert not detect([(1, *polar(0.9, 0), 0.0)])[0]


def test_heading_matters():
    assert detect([(1, *polar(0.6, 180), 0.0)], theta=np.pi)[0]


def test_nearest_of_several():
    pending, other, _, _ = detect([(3, *polar(0.7, 0), 0.0), (4, *polar(0.5, 30), 0.0),
                                   (5, *polar(0.4, 170), 0.0)])
    assert pending and other == 4


def test_no_robots_no_conflict():
    assert detect([]) == (False, -1, 0.0, 0.0)
