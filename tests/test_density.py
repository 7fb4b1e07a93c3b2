"""Density matters as in the literature: with a fixed method, deliveries per robot fall
as the group grows (robots interfere, and there are only 40 pucks)."""

from ei_coordination.config import TrialConfig
from ei_sim.world.runner import run_trial


def test_deliveries_per_robot_fall_with_group_size():
    per_robot = []
    for n in (3, 15, 39):
        delivered = [run_trial(TrialConfig(robots=n, selector="repel", duration_s=300.0), s)
                     .summary.pucks_delivered for s in (1, 2)]
        per_robot.append(sum(delivered) / (2 * n))
    assert per_robot[0] > per_robot[1] > per_robot[2]
