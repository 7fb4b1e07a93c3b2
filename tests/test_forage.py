"""TeamBots' forage control system (ei_coordination.forage): each motor schema's vector
against a hand computation from its Clay source, and the behaviour they make together:
a robot steers round a standing robot to a puck behind it without a conflict event."""

import math
from dataclasses import replace

import numpy as np
import pytest
from numba import njit

from ei_coordination.config import world_config
from ei_coordination.fsm import TaskParams
from ei_coordination.forage import HUGE, attraction, avoid, best_turn, forage_vector, noise_one, swirl
from ei_coordination.params import as_record

from support.helpers import polar

R = 0.247
CFG = world_config("teambots")
P = as_record(TaskParams.from_config(CFG.world, CFG.robot))[0]


def robots(*offsets):
    """Offsets to robot centres, as the observation's (L, 2) columns with their mask."""
    a = np.array(offsets, dtype=float).reshape(-1, 2)
    return a, np.ones(a.shape[0], dtype=np.bool_)


# -- v_Avoid_va(1.5, R + 0.1) --------------------------------------------------------------


def test_avoid_in_the_controlled_zone_is_linear_and_points_away():
    # centre 1.247 m ahead: 1.0 m to the rim; magnitude (1.5 - 1.0) / (1.5 - 0.347)
    off, mask = robots((1.0 + R, 0.0))
    x, y = avoid(off, mask, R, 1.5, R + 0.1)
    assert x == pytest.approx(-(1.5 - 1.0) / (1.5 - (R + 0.1)), abs=1e-12) and y == 0.0


def test_avoid_outside_its_sphere_is_nothing():
    off, mask = robots(polar(1.5 + R + 0.01, 40))
    assert avoid(off, mask, R, 1.5, R + 0.1) == (0.0, 0.0)


def test_avoid_inside_the_safety_zone_is_huge_and_away():
    off, mask = robots(polar(2 * R + 0.05, 90))  # rim 0.297 m away, inside R + 0.1
    x, y = avoid(off, mask, R, 1.5, R + 0.1)
    assert y == pytest.approx(-HUGE) and abs(x) < 1e-12 * HUGE


def test_avoid_sum_longer_than_one_is_cut_to_the_largest_magnitude():
    # two obstacles at right angles, rims 0.5 m away: each 0.867, their sum 1.226 > 1
    m = (1.5 - 0.5) / (1.5 - (R + 0.1))
    off, mask = robots((0.5 + R, 0.0), (0.0, 0.5 + R))
    x, y = avoid(off, mask, R, 1.5, R + 0.1)
    assert math.hypot(x, y) == pytest.approx(m) and x == pytest.approx(y)
    assert math.atan2(y, x) == pytest.approx(math.radians(-135))


# -- v_Swirl_vav(2.0, R + 0.22) ---------------------------------------------------------------


def test_swirl_passes_an_obstacle_on_the_side_away_from_it():
    # goal straight ahead (+x); obstacle 20 deg to the left: BestTurnRad(0, 20 deg) > 0,
    # so tempdir < 0 and the swirl heads at 20 - 90 = -70 deg (pass it on the right)
    off, mask = robots(polar(1.0 + R, 20))
    x, y = swirl(off, mask, R, 2.0, R + 0.22, 0.0)
    mag = (2.0 - 1.0) / (2.0 - (R + 0.22))
    assert math.hypot(x, y) == pytest.approx(mag)
    assert math.degrees(math.atan2(y, x)) == pytest.approx(-70.0)
    off, mask = robots(polar(1.0 + R, -20))  # on the right: pass it on the left, at +70 deg
    x, y = swirl(off, mask, R, 2.0, R + 0.22, 0.0)
    assert math.degrees(math.atan2(y, x)) == pytest.approx(70.0)


def test_swirl_ignores_obstacles_more_than_90_deg_off_the_goal_and_saturates_at_safety():
    off, mask = robots(polar(0.6 + R, 100))
    assert swirl(off, mask, R, 2.0, R + 0.22, 0.0) == (0.0, 0.0)
    off, mask = robots(polar(0.3 + R, 10))  # rim within R + 0.22: magnitude 1, not huge
    x, y = swirl(off, mask, R, 2.0, R + 0.22, 0.0)
    assert math.hypot(x, y) == pytest.approx(1.0)


@njit
def _swirl_every_atan2(robot_offset, robot_mask, radius, sphere, safety, ref):
    """v_Swirl_vav as written before the behind test (issue 33): every obstacle in the
    sphere through atan2 and best_turn; the reference the fast one must equal bit for bit."""
    sx, sy, s_max = 0.0, 0.0, 0.0
    for j in range(robot_offset.shape[0]):
        if not robot_mask[j]:
            continue
        ox, oy = robot_offset[j, 0], robot_offset[j, 1]
        d = math.sqrt(ox * ox + oy * oy)
        r = d - radius if d >= radius else 0.0
        if r < sphere:
            t = math.atan2(oy, ox)
            turn = -best_turn(ref, t)
            if abs(turn) < math.pi / 2:
                side = t - math.pi / 2 if turn < 0 else t + math.pi / 2
                mag = 1.0 if r < safety else (sphere - r) / (sphere - safety)
                sx += mag * math.cos(side)
                sy += mag * math.sin(side)
                s_max = max(s_max, mag)
    n = math.sqrt(sx * sx + sy * sy)
    if n > 0.0:
        sx, sy = sx * s_max / n, sy * s_max / n
    return sx, sy


def test_the_behind_test_leaves_the_swirl_the_same_bit_for_bit():
    """Random scenes, and obstacles at and within a few ulps of 90 deg off the goal (where
    the behind test and the exact one meet, and an ulp either side): the same two floats."""
    rng = np.random.default_rng(33)
    scenes = 0
    for _ in range(3000):
        ref = rng.uniform(-4 * math.pi, 4 * math.pi)
        off = rng.uniform(-3.0, 3.0, (rng.integers(1, 30), 2))
        # some obstacles on the 90 deg lines, some nudged by an ulp
        k = rng.integers(0, 4)
        for j in range(min(k, off.shape[0])):
            a = ref + rng.choice([-1.0, 1.0]) * math.pi / 2
            d = rng.uniform(0.3, 2.2)
            x, y = d * math.cos(a), d * math.sin(a)
            off[j] = (np.nextafter(x, x + rng.choice([-1, 1]) * rng.integers(0, 4)), y)
        mask = np.ones(off.shape[0], dtype=np.bool_)
        want = _swirl_every_atan2(off, mask, R, 2.0, R + 0.22, ref)
        got = swirl(off, mask, R, 2.0, R + 0.22, ref)
        assert np.array(got).tobytes() == np.array(want).tobytes(), (ref, off)
        scenes += want != (0.0, 0.0)
    assert scenes > 1000  # the scenes swirl


# -- v_LinearAttraction_v(0.4, 0.0) and v_Noise_(5) -------------------------------------------


def test_attraction_is_one_outside_0_4_m_and_linear_inside():
    assert attraction(3.0, 4.0, 0.4, 0.0) == pytest.approx((0.6, 0.8))
    x, y = attraction(0.0, -0.1, 0.4, 0.0)
    assert (x, y) == pytest.approx((0.0, -0.25))
    assert attraction(0.0, 0.0, 0.4, 0.0) == (0.0, 0.0)


def test_the_noise_vector_takes_a_new_heading_exactly_every_period():
    rec = np.zeros(1, dtype=[("wander_heading", np.float64), ("wander_left", np.int64)])
    r = rec[0]
    draws = iter([0.25, 0.5] + [0.75, 0.0] * 10)  # first: heading 0.25 turn, phase half
    changes = []
    for tick in range(200):
        u1, u2 = 0.0, 0.0
        if r["wander_left"] <= 1:
            u1, u2 = next(draws), next(draws)
        if noise_one(r, u1, u2, 50.0):
            changes.append((tick, round(r["wander_heading"], 9)))
    assert changes[0] == (0, round(0.5 * math.pi, 9))
    ticks = [t for t, _ in changes]
    assert ticks[1] - ticks[0] == 1 + int(0.5 * 50)  # the first period: a random fraction
    assert all(b - a == 50 for a, b in zip(ticks[1:], ticks[2:]))  # then exactly 5 s
    assert changes[1][1] == round(0.75 * 2 * math.pi, 9)


# -- the weighted sums ------------------------------------------------------------------------


def test_acquire_is_avoid_plus_attraction_plus_swirl_plus_a_fifth_of_the_noise():
    off, mask = robots(polar(1.0 + R, 20))
    goal = (1.0, 0.0)
    noise = math.radians(90)
    x, y = forage_vector(False, *goal, noise, off, mask, P)
    ax, ay = avoid(off, mask, R, 1.5, R + 0.1)
    sx, sy = swirl(off, mask, R, 2.0, R + 0.22, 0.0)
    assert (x, y) == pytest.approx((ax + 1.0 + sx + 0.0, ay + 0.0 + sy + 0.2))
    x, y = forage_vector(True, 0.0, 0.0, noise, off, mask, P)  # WANDER: the whole noise
    wx, wy = swirl(off, mask, R, 2.0, R + 0.1, noise)
    assert (x, y) == pytest.approx((ax + wx, ay + 1.0 + wy))


def test_a_robot_steers_round_a_standing_robot_to_the_puck_behind_it():
    """Robot 0 sees a puck 2.4 m ahead with robot 1 standing (out of fuel) on the line
    between them, 1.2 m away: the forage control system takes it round, and it grasps
    the puck with no conflict event, since the way round is free.  The camera here sees
    3 m all round: with TeamBots' own (1.4 m, 100 deg along the turret, which turns with
    the steering) a robot swirling round an obstacle soon loses the puck from view and
    wanders on, as TeamBots' forage robots do (docs/world.md)."""
    from ei_sim.world.runner import HeadlessLoop, build

    cfg = replace(CFG, robots=2, selector="repel",
                  world=replace(CFG.world, stationary_pucks=1, moving_pucks=0, home_at=(0.1, 0.9),
                                vision_range=3.0, vision_fov_deg=360.0),
                  cost=replace(CFG.cost, scenario="known"))
    world, sensors, ctrl, batch = build(cfg, 5)
    world.place_robot(0, 0.6, 2.5, 0.0)
    world.place_robot(1, 1.8, 2.5, 0.0)
    world.place_puck(0, 3.0, 2.5)
    world.fuel[1] = 0.0  # robot 1 stands where it is, an obstacle
    loop = HeadlessLoop(world, sensors, ctrl, batch)
    closest, events = math.inf, []
    for _ in range(300):
        events += loop.tick()
        d = math.hypot(*(world.robot_pose[0, :2] - world.robot_pose[1, :2]))
        closest = min(closest, d)
        if world.carrying[0] >= 0:
            break
    events += ctrl.finish(world.tick, world.fuel, batch)
    assert world.carrying[0] == 0, "robot 0 never took the puck"
    assert world.robot_pose[1, 0] == pytest.approx(1.8) and world.robot_pose[1, 1] == pytest.approx(2.5)
    assert world.robot_pose[0, 0] > 2.5  # it went past robot 1
    assert closest > cfg.robot.conflict_range  # it kept out of the detector's range
    assert [e for e in events if e.robot == 0] == []
