"""The foraging world: a walled pymunk arena with robots, pucks and a home region.

Pure core: no rclpy, no I/O, no wall clock, no global RNG.  The world owns one
``numpy.random.Generator`` (start poses, puck placement, the pucks' random walk).

Physics: robots are dynamic discs with infinite moment (they turn only when told to),
each pulled as a unicycle by a kinematic control body through a pivot joint of bounded
force, so that the contact solver, not the command, has the last word; they collide
with each other and with the walls.  Pucks are small kinematic discs (robots drive over
them, as in TeamBots); 20 stay put, 20 random-walk until grasped, reflecting at the
walls.  A grasped puck is carried (its body is parked) and, when dropped inside the
home region, delivered: it leaves the arena.  All body data crosses the pymunk
boundary through ``pymunk.batch`` once per tick in each direction, into arrays the
world owns and overwrites in place (``robot_pose``, ``robot_vel``, ``puck_pos``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import NamedTuple

import numpy as np
import pymunk
import pymunk.batch as pbatch
from ei_coordination.config import ConfigError, CostConfig, WorldConfig
from ei_coordination.params import positional
from ei_msgs_py.records import NO_METHOD, Command
from numba import njit

from ei_sim.world.homes import Homes, nearest

ROBOT_CAT, PUCK_CAT, WALL_CAT = 0b001, 0b010, 0b100
_FIELDS_GET = pbatch.BodyFields.POSITION | pbatch.BodyFields.ANGLE | pbatch.BodyFields.VELOCITY | pbatch.BodyFields.ANGULAR_VELOCITY
_FIELDS_SET = pbatch.BodyFields.VELOCITY | pbatch.BodyFields.ANGULAR_VELOCITY
_GET = pbatch.get_body_layout(_FIELDS_GET).fields  # field -> (offset, width) in a record
_N_GET = pbatch.get_body_layout(_FIELDS_GET).float_stride  # floats per record
_SET = pbatch.get_body_layout(_FIELDS_SET).fields
_ANG, _POS, _VEL, _OMG = (_GET[f][0] for f in (pbatch.BodyFields.ANGLE, pbatch.BodyFields.POSITION,
                                               pbatch.BodyFields.VELOCITY, pbatch.BodyFields.ANGULAR_VELOCITY))
_SVEL, _SOMG = _SET[pbatch.BodyFields.VELOCITY][0], _SET[pbatch.BodyFields.ANGULAR_VELOCITY][0]


class PuckState(IntEnum):
    FREE = 0
    CARRIED = 1
    DELIVERED = 2


@dataclass
class Delivery:
    tick: int
    robot: int
    puck: int


_PARK = (-1.0, -1.0)  # where carried and delivered pucks' bodies wait, outside the walls
_PARK_ROW, _PARK_GAP = 128, 1.0  # a world of many pucks parks each on a spot of its own
SHARED_PARK_MAX = 64  # pucks up to which all share the one spot (see park_spot)


def park_spot(k: int, pucks: int, base: tuple[float, float] = _PARK) -> tuple[float, float]:
    """Where puck ``k``'s body waits while carried or once delivered (it touches nothing
    there; the walls hold only the arena).

    Pucks in one spot all overlap, and pymunk's broad phase pairs every two of them each
    step (pairs the shape filter then rejects): a cost growing with the square of the
    pucks put away, most of a step's time in a long trial of thousands of robots
    (docs/benchmarks.md, "Scale").  So a world of more than ``SHARED_PARK_MAX`` pucks
    gives each its own spot, on a grid of rows 1 m apart.  Smaller worlds keep the one
    spot: where a parked body sits is physically irrelevant, but it changes the order in
    which pymunk's tree finds the other pairs, and so the last bits of its contact
    solution; the committed results (40 pucks) were made with the one spot and stay
    bit for bit (``scripts/check_results.py``), for at most 2,016 rejected pairs a step.
    """
    if pucks <= SHARED_PARK_MAX:
        return base
    return (base[0] - _PARK_GAP * (k % _PARK_ROW), base[1] - _PARK_GAP * (k // _PARK_ROW))


class World:
    """One trial's physical state.  ``step(command)`` advances one control period."""

    MODEL = "solver"  # the world model it simulates (``ei_msgs_py.worlds.MODELS``)

    def __init__(self, n_robots: int, cfg: WorldConfig, cost: CostConfig, rng: np.random.Generator):
        self.cfg = cfg
        self.cost = cost
        self.rng = rng
        self.n = n_robots
        self.tick = 0
        self.homes = Homes(cfg.homes(), cfg.arena_size)  # one, or several (a large arena)
        self.home = self.homes.points[0]  # the first (the only one in the paper's world)
        self._coord_rates = np.array(cost.actual_rates() + (0.0,))  # index NO_METHOD (-1) -> 0
        self._motion_rate = cost.actual_motion_rate()

        self.space = pymunk.Space()
        self.space.iterations = cfg.physics_iterations
        # pymunk's defaults are tuned for pixels; in metres a 0.1 slop lets discs sink
        # 10 cm into each other
        self.space.collision_slop = 0.005
        self._add_walls()
        start = self._random_start_poses()
        self.robot_bodies, self.control_bodies = [], []
        for p, th in start:
            body, control = self._add_robot(p, th)
            self.robot_bodies.append(body)
            if control is not None:
                self.control_bodies.append(control)
        m_s, m_m = cfg.stationary_pucks, cfg.moving_pucks
        self.m = m_s + m_m
        self.puck_moving = np.array([False] * m_s + [True] * m_m)
        self.puck_bodies = [self._add_puck(p, bool(mv)) for p, mv in
                            zip(self._random_puck_positions(self.m), self.puck_moving)]
        self.puck_heading = rng.uniform(-math.pi, math.pi, self.m)
        self.puck_state = np.full(self.m, PuckState.FREE, dtype=np.int8)

        self.fuel = np.full(n_robots, cost.fuel_capacity)
        self.carrying = np.full(n_robots, -1, dtype=np.int64)  # puck index or -1
        self.signal = np.zeros(n_robots)
        self.method = np.full(n_robots, NO_METHOD, dtype=np.int64)
        self.deliveries: list[Delivery] = []
        self.fuel_spent = np.zeros(n_robots)

        # pymunk.batch has one record per body, in its own order: find each body's row
        probe = pbatch.Buffer()
        pbatch.get_space_bodies(self.space, pbatch.BodyFields.BODY_ID, probe)
        row = {int(b): k for k, b in enumerate(np.frombuffer(probe.int_buf(), dtype=np.int64))}
        self._n_records = len(row)
        self._robot_rows = np.array([row[b.id] for b in self.robot_bodies], dtype=np.int64)
        self._control_rows = np.array([row[b.id] for b in self.control_bodies], dtype=np.int64)
        self._puck_rows = np.array([row[b.id] for b in self.puck_bodies], dtype=np.int64)
        self._set_buf = np.zeros((self._n_records, 3))
        self._set, self._get = pbatch.Buffer(), pbatch.Buffer()
        self._set.set_float_buf(self._set_buf)  # bound once: pymunk reads the array in place
        self._walk_u = np.zeros(2 * self.m)  # the pucks' random walk's numbers, each tick
        self.robot_pose = np.zeros((n_robots, 3))  # x, y, theta
        self.robot_pos, self.robot_theta = self.robot_pose[:, :2], self.robot_pose[:, 2]
        self.robot_vel = np.zeros((n_robots, 3))  # vx, vy, omega
        self.puck_pos = np.zeros((self.m, 2))  # a carried puck is at its robot's centre
        self._decode_args = positional(
            _decode, 1, robot_rows=self._robot_rows, puck_rows=self._puck_rows,
            carrying=self.carrying, pose=self.robot_pose, vel=self.robot_vel, puck_pos=self.puck_pos,
            width=_N_GET, at_pos=_POS, at_ang=_ANG, at_vel=_VEL, at_omg=_OMG)
        self._init_kernels()
        self._read_state()

    def _init_kernels(self) -> None:
        """The actuation kernel's constants and arguments (arrays updated in place, so the
        tuple is built once)."""
        cfg, cost = self.cfg, self.cost
        # random walk: P(new heading) per tick, speed
        self._walk = np.array(WalkConsts(
            turn_p=cfg.dt / cfg.puck_turn_interval_s, puck_speed=cfg.puck_speed,
            max_speed=cfg.max_speed, max_turn=cfg.max_turn_rate, dt=cfg.dt,
            puck_radius=cfg.puck_radius, arena_size=cfg.arena_size), dtype=np.float64)
        self._actuate_args = positional(
            _actuate, 4, theta=self.robot_theta, fuel=self.fuel, fuel_spent=self.fuel_spent,
            signal=self.signal, method=self.method, coord_rates=self._coord_rates,
            motion_rate=self._motion_rate, limited=cost.limited, puck_moving=self.puck_moving,
            puck_state=self.puck_state, puck_heading=self.puck_heading, u=self._walk_u,
            walk=self._walk, robot_vel=self.robot_vel, robot_rows=self._robot_rows,
            control_rows=self._control_rows, puck_rows=self._puck_rows, puck_pos=self.puck_pos,
            set_buf=self._set_buf, vel=_SVEL, omg=_SOMG)

    # -- construction -------------------------------------------------------------
    def _add_walls(self) -> None:
        s = self.cfg.arena_size
        corners = [(0, 0), (s, 0), (s, s), (0, s)]
        for a, b in zip(corners, corners[1:] + corners[:1]):
            seg = pymunk.Segment(self.space.static_body, a, b, 0.0)
            seg.friction = 0.0
            seg.elasticity = 0.0
            seg.filter = pymunk.ShapeFilter(categories=WALL_CAT, mask=ROBOT_CAT | PUCK_CAT)
            self.space.add(seg)

    def _add_robot(self, pos: np.ndarray, theta: float) -> tuple[pymunk.Body, pymunk.Body]:
        """A robot disc, driven through a kinematic control body and a pivot joint of
        bounded force (pymunk's top-down vehicle idiom): the contact solver, not our
        velocity command, has the last word, so robots push but do not sink into each
        other or the walls."""
        body = pymunk.Body(self.cfg.robot_mass, math.inf)
        body.position = (float(pos[0]), float(pos[1]))
        body.angle = float(theta)
        shape = pymunk.Circle(body, self.cfg.robot_radius)
        shape.friction = 0.0
        shape.elasticity = 0.0
        shape.filter = pymunk.ShapeFilter(categories=ROBOT_CAT, mask=ROBOT_CAT | WALL_CAT)
        control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        control.position = body.position
        drive = pymunk.PivotJoint(control, body, (0, 0), (0, 0))
        drive.max_bias = 0.0  # velocity coupling only
        drive.max_force = self.cfg.robot_mass * 20.0  # N: up to 2 g of traction
        self.space.add(body, shape, control, drive)
        return body, control

    def _add_puck(self, pos: np.ndarray, moving: bool) -> pymunk.Body:
        """A puck: a kinematic disc.  Nothing pushes a puck (robots drive over them, as
        in TeamBots), so the solver has no work with them; a moving puck's random walk
        sets its velocity each tick and reflects its heading at the walls."""
        body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        body.position = (float(pos[0]), float(pos[1]))
        shape = pymunk.Circle(body, self.cfg.puck_radius)
        shape.friction = 0.0
        shape.elasticity = 1.0
        shape.filter = pymunk.ShapeFilter(categories=PUCK_CAT, mask=WALL_CAT)
        self.space.add(body, shape)
        return body

    def _random_start_poses(self) -> list[tuple[np.ndarray, float]]:
        """Random sequential placement of non-overlapping robots (rejection sampling; the
        placed robots are looked up in a grid, so placing N robots is O(N))."""
        c = self.cfg
        lo = c.robot_radius + c.start_clearance
        hi = c.arena_size - lo
        min_d = 2 * c.robot_radius + c.start_clearance
        placed: list[np.ndarray] = []
        cells: dict[tuple[int, int], list[np.ndarray]] = {}  # the placed, by cells of side min_d

        def clear_of_all(p: np.ndarray) -> bool:  # the robots closer than min_d are in 3 x 3 cells
            cx, cy = int(p[0] // min_d), int(p[1] // min_d)
            return all(math.hypot(p[0] - q[0], p[1] - q[1]) >= min_d
                       for gx in (cx - 1, cx, cx + 1) for gy in (cy - 1, cy, cy + 1)
                       for q in cells.get((gx, gy), ()))

        for i in range(self.n):
            for _attempt in range(5000):
                p = self.rng.uniform(lo, hi, 2)
                if clear_of_all(p):
                    placed.append(p)
                    cells.setdefault((int(p[0] // min_d), int(p[1] // min_d)), []).append(p)
                    break
            else:  # random placement jammed: the lattice that WorldConfig.max_robots counts
                placed = self._lattice_start_positions()
                break
        thetas = self.rng.uniform(-math.pi, math.pi, self.n)
        return list(zip(placed, thetas))

    def _lattice_start_positions(self) -> list[np.ndarray]:
        """Start positions on the square lattice whose size ``WorldConfig.max_robots`` is
        (k x k sites at a pitch of at least one robot diameter plus the clearance): the
        robots take ``n`` sites drawn at random, each moved by a random jitter that keeps
        every pair and every wall clear.  Used only when random sequential placement jams
        (about 49 robots in the 5 m arena), so every group size up to ``max_robots`` fits
        and the runs that placed at random are unchanged."""
        c = self.cfg
        lo = c.robot_radius + c.start_clearance
        hi = c.arena_size - lo
        pitch = 2 * c.robot_radius + c.start_clearance
        k = int((hi - lo) // pitch) + 1
        if self.n > k * k:
            raise ConfigError(f"{self.n} robots do not fit in a {c.arena_size:g} m arena "
                              f"(at most {k * k})")
        step = (hi - lo) / (k - 1) if k > 1 else 0.0
        jitter = max(0.0, (step - pitch) / 2) if k > 1 else 0.0
        sites = self.rng.choice(k * k, size=self.n, replace=False)
        out = []
        for s in sites:
            base = np.array([lo + (s % k) * step, lo + (s // k) * step]) if k > 1 \
                else np.array([(lo + hi) / 2, (lo + hi) / 2])
            out.append(np.clip(base + self.rng.uniform(-jitter, jitter, 2), lo, hi))
        return out

    def _random_puck_positions(self, m: int) -> np.ndarray:
        """Pucks anywhere in the arena but within ``puck_clearance`` of home."""
        c = self.cfg
        lo = c.puck_margin
        hi = c.arena_size - lo
        clear = c.puck_clearance
        out = np.empty((m, 2))
        k = tries = 0
        while k < m:
            tries += 1
            if tries > 1000 * m + 100_000:  # rejection sampling that cannot succeed
                raise ConfigError(f"could not place {m} pucks away from home in a "
                                  f"{c.arena_size:g} m arena (placed {k})")
            p = self.rng.uniform(lo, hi, 2)
            if np.hypot(*(p - self.home_nearest(p))) > clear:
                out[k] = p
                k += 1
        return out

    def home_nearest(self, p: np.ndarray) -> np.ndarray:
        """The home point nearest ``p`` (2,)."""
        return self.homes.points[nearest(float(p[0]), float(p[1]), self.homes.arrays)]

    # -- state ------------------------------------------------------------------------
    def _read_state(self) -> None:
        """Body positions, angles and velocities out of pymunk, into the world's arrays
        (written in place: views such as ``robot_pos`` stay valid)."""
        buf = self._get
        buf.clear()
        pbatch.get_space_bodies(self.space, _FIELDS_GET, buf)
        _decode(np.frombuffer(buf.float_buf(), dtype=np.float64), *self._decode_args)

    def place_robot(self, i: int, x: float, y: float, theta: float) -> None:
        """Put robot i at a pose (scenario set-up and tests)."""
        body = self.robot_bodies[i]
        body.position = (float(x), float(y))
        body.angle = float(theta)
        body.velocity = (0.0, 0.0)
        self.space.reindex_shapes_for_body(body)
        self._read_state()

    def place_puck(self, k: int, x: float, y: float) -> None:
        """Put a free puck somewhere (scenario set-up and tests)."""
        body = self.puck_bodies[k]
        body.position = (float(x), float(y))
        body.velocity = (0.0, 0.0)
        self.space.reindex_shapes_for_body(body)
        self._read_state()

    @property
    def alive(self) -> np.ndarray:
        """Robots that can still move (always all of them when fuel is unlimited)."""
        if not self.cost.limited:
            return np.ones(self.n, dtype=bool)
        return self.fuel > 0.0

    @property
    def delivered(self) -> int:
        return len(self.deliveries)

    # -- dynamics ---------------------------------------------------------------------
    def step(self, cmd: Command) -> None:
        c = self.cfg
        if _asks(cmd.grasp, cmd.drop):
            if cmd.grasp.any():
                self._grasp(np.flatnonzero(cmd.grasp & self.alive & (self.carrying < 0)))
            if cmd.drop.any():
                self._drop(np.flatnonzero(cmd.drop & self.alive & (self.carrying >= 0)))
        self.rng.random(out=self._walk_u)  # the pucks' random walk's numbers for this tick
        _actuate(cmd.v, cmd.w, cmd.signal, cmd.method, *self._actuate_args)
        pbatch.set_space_bodies(self.space, _FIELDS_SET, self._set)
        h = c.dt / c.physics_substeps
        for _ in range(c.physics_substeps):
            self.space.step(h)
        self.tick += 1
        self._read_state()

    def _grasp(self, robots: np.ndarray) -> None:
        """Each asking robot takes the nearest free puck in its gripper (robot order)."""
        c = self.cfg
        cos_half = math.cos(math.radians(c.gripper_fov_deg) / 2)
        for i in robots:
            free = np.flatnonzero(self.puck_state == PuckState.FREE)
            if free.size == 0:
                return
            d = self.puck_pos[free] - self.robot_pos[i]
            dist = np.hypot(d[:, 0], d[:, 1])
            h = np.array([math.cos(self.robot_theta[i]), math.sin(self.robot_theta[i])])
            ok = (dist <= c.gripper_range) & (d @ h >= dist * cos_half)
            if ok.any():
                k = free[np.flatnonzero(ok)[np.argmin(dist[ok])]]
                self.puck_state[k] = PuckState.CARRIED
                self.carrying[i] = k
                self.puck_bodies[k].position = park_spot(int(k), self.m)  # outside the walls
                self.puck_bodies[k].velocity = (0.0, 0.0)

    def _drop(self, robots: np.ndarray) -> None:
        """Release the carried puck: inside home it is delivered, elsewhere it lies there."""
        for i in robots:
            k = int(self.carrying[i])
            self.carrying[i] = -1
            if np.hypot(*(self.robot_pos[i] - self.home_nearest(self.robot_pos[i]))) <= self.cfg.home_radius:
                self.puck_state[k] = PuckState.DELIVERED
                self.deliveries.append(Delivery(self.tick, int(i), k))
            else:
                self.puck_state[k] = PuckState.FREE
                self.puck_bodies[k].position = tuple(float(x) for x in self.robot_pos[i])


_FREE = int(PuckState.FREE)


@njit(cache=True)
def _asks(grasp, drop):
    """Does any robot ask to grasp or to drop (a cheaper test than two ``any()``)."""
    for i in range(grasp.shape[0]):
        if grasp[i] or drop[i]:
            return True
    return False


@njit(cache=True)
def _decode(rec, robot_rows, puck_rows, carrying, pose, vel, puck_pos, width, at_pos, at_ang,
            at_vel, at_omg):
    """pymunk.batch records (``width`` floats each, in pymunk's body order) -> the robots'
    poses and velocities and the pucks' positions; a carried puck is where its robot is."""
    for i in range(robot_rows.shape[0]):
        r = robot_rows[i] * width
        pose[i, 0], pose[i, 1], pose[i, 2] = rec[r + at_pos], rec[r + at_pos + 1], rec[r + at_ang]
        vel[i, 0], vel[i, 1], vel[i, 2] = rec[r + at_vel], rec[r + at_vel + 1], rec[r + at_omg]
    for k in range(puck_rows.shape[0]):
        r = puck_rows[k] * width
        puck_pos[k, 0], puck_pos[k, 1] = rec[r + at_pos], rec[r + at_pos + 1]
    for i in range(carrying.shape[0]):
        if carrying[i] >= 0:
            puck_pos[carrying[i], 0], puck_pos[carrying[i], 1] = pose[i, 0], pose[i, 1]


class WalkConsts(NamedTuple):
    """The solver world's actuation constants (``_actuate``), handed over as a float64
    array read at the ``W_*`` indices of its fields."""
    turn_p: float  # probability a tick that a moving puck takes a new heading
    puck_speed: float
    max_speed: float
    max_turn: float
    dt: float
    puck_radius: float
    arena_size: float


W_TURN_P, W_PUCK_SPEED, W_MAX_SPEED, W_MAX_TURN, W_DT, W_PUCK_RADIUS, W_ARENA = (
    WalkConsts._fields.index(f) for f in (
        "turn_p", "puck_speed", "max_speed", "max_turn", "dt", "puck_radius", "arena_size"))


@njit(cache=True)
def _actuate(v_cmd, w_cmd, signal_cmd, method_cmd, theta, fuel, fuel_spent, signal, method,
             coord_rates, motion_rate, limited, puck_moving, puck_state, puck_heading, u, walk,
             robot_vel, robot_rows, control_rows, puck_rows, puck_pos, set_buf, vel, omg):
    """Commands -> body velocities (unicycle, limits; robots out of fuel stop), fuel
    burn, displayed signals; and the moving free pucks' random walk (a new heading with
    probability ``walk.turn_p`` a tick, drawn from ``u``; ``walk``: :class:`WalkConsts`)."""
    turn_p, puck_speed, max_speed = walk[W_TURN_P], walk[W_PUCK_SPEED], walk[W_MAX_SPEED]
    max_turn, dt = walk[W_MAX_TURN], walk[W_DT]
    lo, hi = walk[W_PUCK_RADIUS], walk[W_ARENA] - walk[W_PUCK_RADIUS]  # a puck's centre stays this far from the walls
    n, m = v_cmd.shape[0], puck_heading.shape[0]
    for i in range(n):
        v = w = 0.0
        signal[i] = 0.0
        method[i] = -1
        if fuel[i] > 0.0 or not limited:
            v = min(max(v_cmd[i], -max_speed), max_speed)
            w = min(max(w_cmd[i], -max_turn), max_turn)
            signal[i] = signal_cmd[i]
            method[i] = method_cmd[i]
            if limited:
                burn = motion_rate * abs(v) * dt + coord_rates[method[i]] * dt
                burn = min(burn, fuel[i])
                fuel[i] -= burn
                fuel_spent[i] += burn
        c, r = control_rows[i], robot_rows[i]
        set_buf[c, vel] = v * math.cos(theta[i])
        set_buf[c, vel + 1] = v * math.sin(theta[i])
        set_buf[c, omg] = 0.0
        set_buf[r, vel] = robot_vel[i, 0]  # the disc keeps its velocity: the joint drives it
        set_buf[r, vel + 1] = robot_vel[i, 1]
        set_buf[r, omg] = w
    for k in range(m):
        if u[k] < turn_p:
            puck_heading[k] = (2.0 * u[m + k] - 1.0) * math.pi
        speed = puck_speed if puck_moving[k] and puck_state[k] == 0 else 0.0
        if speed > 0.0:  # reflect off the walls
            cx, cy = math.cos(puck_heading[k]), math.sin(puck_heading[k])
            nx, ny = puck_pos[k, 0] + speed * cx * dt, puck_pos[k, 1] + speed * cy * dt
            if nx < lo or nx > hi:
                cx = -cx
            if ny < lo or ny > hi:
                cy = -cy
            puck_heading[k] = math.atan2(cy, cx)
        p = puck_rows[k]
        set_buf[p, vel] = speed * math.cos(puck_heading[k])
        set_buf[p, vel + 1] = speed * math.sin(puck_heading[k])
        set_buf[p, omg] = 0.0

