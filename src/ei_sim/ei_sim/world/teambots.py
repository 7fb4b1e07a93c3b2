"""TeamBots' foraging world (``world.model = "teambots"``), from its source.

Pure core, like :mod:`ei_sim.world.solver`, whose :class:`~ei_sim.world.solver.World` it extends: the
same arrays, the same start-pose and puck placement draws, the same interface
(``step(command)``, ``robot_pose``, ``puck_pos``, deliveries, fuel).  What differs is
how things move and touch, as TeamBots' ``SimpleN150Sim``, ``SquiggleBallSim`` and
``AttractorSim`` do it (docs/world.md lists every constant and its source file):

* **Robots** move one after the other, in index order (TeamBots steps its objects in
  turn).  A robot's command is a wanted heading and a speed: ``v`` is the speed and
  ``w * dt`` the turn that would face the wanted heading (``geometry.head_for``).  The
  *turret* (camera and gripper, the pose's theta) turns toward the wanted heading at
  ``max_turn_rate``; the *body* turns toward it at the same rate, or toward its
  opposite and drives in reverse when it is more than 90 deg off; then the robot moves
  ``v * dt`` along the body.  At a wall the position is clamped and that component of
  the move dropped; a move that would bring its centre closer than 2R to another
  robot's (where that robot is *now*: those before it in the order have moved) is
  cancelled, and the robot stays where it is.  No sliding, no shoving.  The other
  robots are found through a uniform grid, so a tick is O(N).
* **Pucks** are pymunk discs pushed by the robots and held in by the walls.  A robot
  pushes with a disc of radius R - r, so a pushed puck's centre sits at R from the
  robot's, on its rim, as TeamBots moves a pushed puck; pucks do not touch each other.
  A stationary puck moves only when pushed.  A moving puck runs at ``puck_speed``
  with a new uniform heading every ``puck_turn_interval_s`` (one fixed period for all)
  and whenever it touches a wall or a robot.
* **Gripper**: a robot asking to grasp takes the first free puck (in index order)
  whose centre is within ``gripper_capture_radius`` of the point R ahead of it along
  its turret, before its move and again after it (TeamBots checks in both places
  while the gripper is in trigger mode).  Putting a puck down within ``home_radius``
  of home delivers it.

The robots' poses are pymunk's kinematic bodies, moved by velocity: the kernel
computes each robot's new position, sets the velocity that takes it there in one step,
and predicts where pymunk will put it (``p + v * dt``, the same floating-point
operations) so that the robots after it see exactly the positions pymunk will report.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pymunk
import pymunk.batch as pbatch
from ei_coordination.params import positional
from numba import njit

from ei_sim.world.grid import Grid, unpack, window, worthwhile
from ei_sim.world.grid import build as build_grid
from ei_sim.world.homes import nearest
from ei_sim.world.solver import _FIELDS_GET as _FIELDS_GET_ALL
from ei_sim.world.solver import (
    _FIELDS_SET,
    _N_GET,
    _SOMG,
    _SVEL,
    _VEL,
    PUCK_CAT,
    ROBOT_CAT,
    WALL_CAT,
    Delivery,
    PuckState,
    World,
    _decode,
    park_spot,
)

_FREE, _CARRIED, _DELIVERED = (int(PuckState.FREE), int(PuckState.CARRIED),
                                int(PuckState.DELIVERED))
_PARK = (-10.0, -10.0)  # where carried and delivered pucks' bodies wait, far outside the walls
_WALL_THICKNESS = 0.5  # m: thick walls, so that no squeezed puck tunnels through one
_TOUCH = 1e-3  # m: a moving puck closer than this to a wall or a robot's rim touches it


class TeamBotsConsts(NamedTuple):
    """The TeamBots world's kernel constants (``_move_robots``, ``_touching``), handed over
    as a float64 array (a record would be re-typed on every call) read at the ``K_*``
    indices of its fields."""
    radius: float  # robot radius (m)
    arena: float  # arena side (m)
    max_speed: float
    max_turn: float
    dt: float
    cell: float  # the neighbour grid's cell side (m)
    nc: float  # cells per side (an integer)
    puck_speed: float
    puck_radius: float
    touch: float  # _TOUCH


(K_RADIUS, K_ARENA, K_MAX_SPEED, K_MAX_TURN, K_DT, K_CELL, K_NC, K_PUCK_SPEED, K_PUCK_RADIUS,
 K_TOUCH) = (TeamBotsConsts._fields.index(f) for f in (
     "radius", "arena", "max_speed", "max_turn", "dt", "cell", "nc", "puck_speed", "puck_radius",
     "touch"))

#: the arrays of the robots and of the pucks that the TeamBots kernels read and write,
#: each group one argument (a tuple in this order, built by :func:`_group`), indexed in
#: the kernels with the ``R_*`` and ``P_*`` constants; ``COST``: the fuel burn's rates
ROBOT_ARRAYS = ("pose", "body", "vel", "rows", "fuel", "fuel_spent", "signal", "method")
PUCK_ARRAYS = ("pos", "moving", "state", "heading", "u", "touched", "pushed", "vel", "rows")
COST = ("coord_rates", "motion_rate", "limited")
R_POSE, R_BODY, R_VEL, R_ROWS, R_FUEL, R_FUEL_SPENT, R_SIGNAL, R_METHOD = (
    ROBOT_ARRAYS.index(f) for f in ("pose", "body", "vel", "rows", "fuel", "fuel_spent", "signal",
                                    "method"))
P_POS, P_MOVING, P_STATE, P_HEADING, P_U, P_TOUCHED, P_PUSHED, P_VEL, P_ROWS = (
    PUCK_ARRAYS.index(f) for f in ("pos", "moving", "state", "heading", "u", "touched", "pushed",
                                   "vel", "rows"))
C_COORD_RATES, C_MOTION_RATE, C_LIMITED = (COST.index(f) for f in ("coord_rates", "motion_rate",
                                                                    "limited"))


def _group(fields: tuple[str, ...], **named) -> tuple:
    """The values of ``fields`` given by name, as a tuple in that order (every field
    named, only fields: a TypeError at once otherwise, as :func:`positional`)."""
    if set(named) != set(fields):
        raise TypeError(f"fields missing {sorted(set(fields) - set(named))}, "
                        f"unknown {sorted(set(named) - set(fields))}")
    return tuple(named[f] for f in fields)


class TeamBotsWorld(World):
    """One trial's physical state in TeamBots' world model."""

    MODEL = "teambots"

    # -- construction -------------------------------------------------------------
    def _add_walls(self) -> None:
        """Four thick static walls whose inner faces are the arena's edges (pucks only:
        the robots clamp themselves, as TeamBots does)."""
        s, t = self.cfg.arena_size, _WALL_THICKNESS
        lines = [((-t, -t), (s + t, -t)), ((s + t, -t), (s + t, s + t)),
                 ((s + t, s + t), (-t, s + t)), ((-t, s + t), (-t, -t))]
        for a, b in lines:
            seg = pymunk.Segment(self.space.static_body, a, b, t)
            seg.friction = 0.0
            seg.elasticity = 0.0
            seg.filter = pymunk.ShapeFilter(categories=WALL_CAT, mask=PUCK_CAT)
            self.space.add(seg)

    def _add_robot(self, pos: np.ndarray, theta: float) -> tuple[pymunk.Body, None]:
        """A robot: a kinematic body (the kernel decides where it goes) whose pushing disc,
        of radius R - r, touches only pucks."""
        body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        body.position = (float(pos[0]), float(pos[1]))
        body.angle = float(theta)
        shape = pymunk.Circle(body, max(self.cfg.robot_radius - self.cfg.puck_radius, 1e-3))
        shape.friction = 0.0
        shape.elasticity = 0.0
        shape.filter = pymunk.ShapeFilter(categories=ROBOT_CAT, mask=PUCK_CAT)
        self.space.add(body, shape)
        return body, None

    def _add_puck(self, pos: np.ndarray, moving: bool) -> pymunk.Body:
        """A puck: a dynamic disc that robots push and walls stop (its velocity is set
        every tick: a pushed puck moves only while it is pushed)."""
        body = pymunk.Body(1.0, math.inf)
        body.position = (float(pos[0]), float(pos[1]))
        shape = pymunk.Circle(body, self.cfg.puck_radius)
        shape.friction = 0.0
        shape.elasticity = 0.0
        shape.filter = pymunk.ShapeFilter(categories=PUCK_CAT, mask=ROBOT_CAT | WALL_CAT)
        self.space.add(body, shape)
        return body

    def _init_kernels(self) -> None:
        c, cost = self.cfg, self.cost
        self.body_heading = self.robot_theta.copy()  # the drive's heading; theta is the turret
        self._touched = np.zeros(self.m, dtype=np.bool_)  # a moving puck touched a wall or robot
        self._pushed = np.zeros(self.m, dtype=np.bool_)  # a free puck touches a robot's rim
        self.puck_vel = np.zeros((self.m, 2))  # as pymunk's contact solve left them
        self._turn_ticks = max(1, int(round(c.puck_turn_interval_s / c.dt)))
        max_step = c.max_speed * c.dt
        # a grid cell holds every robot that can come within 2R (or touch a puck) this tick
        self._cell = 2.0 * c.robot_radius + 2.0 * max_step + 2.0 * _TOUCH
        nc = max(1, int(math.ceil(c.arena_size / self._cell)))
        pucks = Grid(c.arena_size, self._cell, self.m)  # the gripper's: free pucks
        self._gripper_grid = pucks.packed(max(1, int(math.ceil(c.gripper_capture_radius / pucks.cell))))
        self.neighbour_grid = worthwhile(c.arena_size, self._cell)
        self._grid_head = np.full(nc * nc, -1, dtype=np.int64)
        self._grid_next = np.full(self.n, -1, dtype=np.int64)
        self._consts = np.array(TeamBotsConsts(
            radius=c.robot_radius, arena=c.arena_size, max_speed=c.max_speed,
            max_turn=c.max_turn_rate, dt=c.dt, cell=self._cell, nc=float(nc), puck_speed=c.puck_speed,
            puck_radius=c.puck_radius, touch=_TOUCH), dtype=np.float64)
        robots = _group(ROBOT_ARRAYS, pose=self.robot_pose, body=self.body_heading,
                        vel=self.robot_vel, rows=self._robot_rows, fuel=self.fuel,
                        fuel_spent=self.fuel_spent, signal=self.signal, method=self.method)
        pucks = _group(PUCK_ARRAYS, pos=self.puck_pos, moving=self.puck_moving,
                       state=self.puck_state, heading=self.puck_heading, u=self._walk_u,
                       touched=self._touched, pushed=self._pushed, vel=self.puck_vel,
                       rows=self._puck_rows)
        grid = (self._grid_head, self._grid_next)  # the robots' neighbour grid: heads, links
        self._actuate_args = positional(
            _move_robots, 5, robots=robots, pucks=pucks, grid=grid, set_buf=self._set_buf,
            cost=_group(COST, coord_rates=self._coord_rates, motion_rate=self._motion_rate,
                        limited=cost.limited), k=self._consts)
        self._touch_args = positional(_touching, robots=robots, pucks=pucks, grid=grid,
                                      k=self._consts)
        self._vel_args = positional(_puck_velocities, 1, puck_rows=self._puck_rows,
                                    puck_vel=self.puck_vel, width=_N_GET, at_vel=_VEL)
        self._captured = np.zeros(self.n, dtype=np.int64)  # pucks taken by one _capture call
        self._captured_n = np.zeros(1, dtype=np.int64)
        self._drops = np.zeros((self.n, 3), dtype=np.int64)  # (robot, puck, delivered) per release
        self._bind_kernel_args()

    def set_neighbour_grid(self, on: bool) -> None:
        """Whether the gripper looks pucks up in its grid (by default where the grid is
        worthwhile) or scans them in index order (the oracle the tests hold it to)."""
        self.neighbour_grid = bool(on)
        self._bind_kernel_args()

    def _bind_kernel_args(self) -> None:
        c, cost = self.cfg, self.cost
        self._capture_args = positional(
            _capture, 1, fuel=self.fuel, limited=cost.limited, carrying=self.carrying,
            pose=self.robot_pose, puck_pos=self.puck_pos, puck_state=self.puck_state,
            offset=c.robot_radius, capture2=c.gripper_capture_radius ** 2, taken=self._captured,
            n_taken=self._captured_n, grid=self._gripper_grid if self.neighbour_grid else None)
        self._release_args = positional(
            _release, 1, fuel=self.fuel, limited=cost.limited, carrying=self.carrying,
            pose=self.robot_pose, puck_pos=self.puck_pos, puck_state=self.puck_state,
            homes=self.homes.arrays, home_radius=c.home_radius, offset=c.robot_radius,
            drops=self._drops)
        # the compiled halves of a step: before pymunk (grasp, drop, move) and after it
        # (read the bodies back, touches, grasp again)
        self._pre_args = positional(_before_step, 7, capture_args=self._capture_args,
                                    release_args=self._release_args, actuate_args=self._actuate_args)
        self._post_args = positional(_after_step, 2, decode_args=self._decode_args,
                                     vel_args=self._vel_args, touch_args=self._touch_args,
                                     capture_args=self._capture_args)

    # -- state ------------------------------------------------------------------------
    def place_robot(self, i: int, x: float, y: float, theta: float) -> None:
        super().place_robot(i, x, y, theta)
        self.body_heading[i] = self.robot_theta[i]

    # -- dynamics ---------------------------------------------------------------------
    def step(self, cmd) -> None:
        c = self.cfg
        self.rng.random(out=self._walk_u[:self.m])  # new headings for the moving pucks
        turn_all = (self.tick + 1) % self._turn_ticks == 0
        taken, put = _before_step(cmd.grasp, cmd.drop, cmd.v, cmd.w, cmd.signal, cmd.method,
                                  turn_all, *self._pre_args)
        if taken:
            self._park()
        if put:
            self._record_drops(put)
        pbatch.set_space_bodies(self.space, _FIELDS_SET, self._set)
        for _ in range(c.physics_substeps):
            self.space.step(c.dt / c.physics_substeps)
        self.tick += 1
        buf = self._get
        buf.clear()
        pbatch.get_space_bodies(self.space, _FIELDS_GET_ALL, buf)
        # trigger mode: the gripper checks again after the move (a robot that took a puck
        # before it now carries one and is skipped)
        if _after_step(np.frombuffer(buf.float_buf(), dtype=np.float64), cmd.grasp, *self._post_args):
            self._park()

    def _record_drops(self, put: int) -> None:
        """The puck releases ``_before_step`` made: deliveries are recorded, a puck put
        down elsewhere gets its body back at the gripper point."""
        for i, k, delivered in self._drops[:put]:
            if delivered:
                self.deliveries.append(Delivery(self.tick, int(i), int(k)))
            else:
                self.puck_bodies[k].position = (float(self.puck_pos[k, 0]), float(self.puck_pos[k, 1]))

    def _park(self) -> None:
        """The pucks just taken (``_capture``): their bodies wait outside the walls."""
        for k in self._captured[:self._captured_n[0]]:
            self.puck_bodies[k].position = park_spot(int(k), self.m, _PARK)
            self.puck_bodies[k].velocity = (0.0, 0.0)

    def _drop(self, robots: np.ndarray) -> None:
        """Release the carried puck of each of ``robots`` (scenario set-up and tests;
        ``step`` does this): within ``home_radius`` of home it is delivered, elsewhere it
        is put down at the gripper point, R ahead (``AttractorSim.putDown``)."""
        ask = np.zeros(self.n, dtype=np.bool_)
        ask[robots] = True
        put = _release(ask, *self._release_args)
        if put:
            self._record_drops(put)

    def _grasp(self, robots: np.ndarray) -> None:
        """Each of ``robots`` that asks takes the first free puck within the capture
        radius of its gripper point (scenario set-up and tests; ``step`` does this)."""
        ask = np.zeros(self.n, dtype=np.bool_)
        ask[robots] = True
        if _capture(ask, *self._capture_args):
            self._park()


@njit(cache=True)
def _release(ask, fuel, limited, carrying, pose, puck_pos, puck_state, homes, home_radius, offset,
             drops):
    """Every robot that asks to drop, can move and carries a puck lets it go, in index
    order: within ``home_radius`` of its nearest home (``homes``: :class:`~ei_sim.world.
    homes.Homes` arrays) it is delivered, elsewhere it is put down
    at the gripper point.  The releases go to ``drops`` rows (robot, puck, delivered);
    returns their number."""
    n = 0
    for i in range(ask.shape[0]):
        if not ask[i] or carrying[i] < 0 or (limited and fuel[i] <= 0.0):
            continue
        k = carrying[i]
        carrying[i] = -1
        home = homes[0][nearest(pose[i, 0], pose[i, 1], homes)]
        delivered = math.hypot(pose[i, 0] - home[0], pose[i, 1] - home[1]) <= home_radius
        if delivered:
            puck_state[k] = _DELIVERED
        else:
            puck_state[k] = _FREE
            puck_pos[k, 0] = pose[i, 0] + offset * math.cos(pose[i, 2])
            puck_pos[k, 1] = pose[i, 1] + offset * math.sin(pose[i, 2])
        drops[n, 0], drops[n, 1], drops[n, 2] = i, k, 1 if delivered else 0
        n += 1
    return n


@njit(cache=True)
def _before_step(grasp, drop, v, w, signal, method, turn_all, capture_args, release_args,
                 actuate_args):
    """The compiled part of a step before pymunk's: grasps, releases, the robots' moves
    and the pucks' velocities.  Returns (pucks taken, releases)."""
    taken = _capture(grasp, *capture_args)
    put = 0
    for i in range(drop.shape[0]):
        if drop[i]:
            put = _release(drop, *release_args)
            break
    _move_robots(v, w, signal, method, turn_all, *actuate_args)
    return taken, put


@njit(cache=True)
def _after_step(rec, grasp, decode_args, vel_args, touch_args, capture_args):
    """The compiled part of a step after pymunk's: the bodies read back, the pucks'
    touches, and the gripper's second look.  Returns the pucks taken."""
    _decode(rec, *decode_args)
    _puck_velocities(rec, *vel_args)
    _touching(*touch_args)
    return _capture(grasp, *capture_args)


@njit(cache=True)
def _capture(ask, fuel, limited, carrying, pose, puck_pos, puck_state, offset, capture2, taken,
             n_taken, grid):
    """Every robot that asks to grasp, can move and carries nothing takes the first free
    puck (index order) whose centre is within the capture radius of its gripper point,
    ``offset`` ahead along its turret; robots in index order.  The pucks taken go to
    ``taken[:n_taken[0]]``; returns their number.  ``grid`` (``Grid.packed``, or None:
    numba compiles the scan apart): given, the free pucks are looked up in a neighbour
    grid (:mod:`ei_sim.world.grid`, built at the first robot that asks) and the lowest
    index within the radius is the one taken, as the scan in index order takes it."""
    if grid is not None:
        start, items, cidx, cell, nc, reach = unpack(grid)
    built = False
    n = 0
    for i in range(ask.shape[0]):
        if not ask[i] or carrying[i] >= 0 or (limited and fuel[i] <= 0.0):
            continue
        gx = pose[i, 0] + offset * math.cos(pose[i, 2])
        gy = pose[i, 1] + offset * math.sin(pose[i, 2])
        best = -1
        if grid is not None:
            if not built:
                build_grid(puck_pos, puck_state, _FREE, cell, nc, start, items, cidx)
                built = True
            x0, x1, y0, y1 = window(gx, gy, cell, nc, reach)
            for qy in range(y0, y1):
                for c in range(qy * nc + x0, qy * nc + x1):
                    for t in range(start[c], start[c + 1]):
                        k = items[t]
                        if best >= 0 and k > best:
                            break  # a cell lists its pucks in index order
                        if puck_state[k] == _FREE:  # not taken by a robot before this one
                            dx, dy = puck_pos[k, 0] - gx, puck_pos[k, 1] - gy
                            if dx * dx + dy * dy < capture2:
                                best = k
                                break
        else:
            for k in range(puck_pos.shape[0]):
                if puck_state[k] == _FREE:
                    dx, dy = puck_pos[k, 0] - gx, puck_pos[k, 1] - gy
                    if dx * dx + dy * dy < capture2:
                        best = k
                        break
        if best >= 0:
            puck_state[best] = _CARRIED
            carrying[i] = best
            puck_pos[best, 0], puck_pos[best, 1] = pose[i, 0], pose[i, 1]
            taken[n] = best
            n += 1
    n_taken[0] = n
    return n


@njit(cache=True, inline="always")
def _wrap(a):
    """An angle to (-pi, pi] (arithmetic: no trigonometry when it already is)."""
    if -math.pi < a <= math.pi:
        return a
    two_pi = 2.0 * math.pi
    a -= two_pi * math.floor((a + math.pi) / two_pi)  # to [-pi, pi)
    return math.pi if a <= -math.pi else a


@njit(cache=True, inline="always")
def _turn(frm, to, limit):
    """TeamBots' ``BestTurnRad`` clamped to +-limit: the turn from ``frm`` toward ``to``."""
    t = _wrap(to - frm)
    return min(max(t, -limit), limit)


@njit(cache=True)
def _build_grid(pose, head, nxt, cell, nc):
    head[:] = -1
    for i in range(pose.shape[0]):
        cx = min(max(int(pose[i, 0] / cell), 0), nc - 1)
        cy = min(max(int(pose[i, 1] / cell), 0), nc - 1)
        c = cy * nc + cx
        nxt[i] = head[c]
        head[c] = i


@njit(cache=True)
def _move_robots(v_cmd, w_cmd, signal_cmd, method_cmd, turn_all, robots, pucks, grid, set_buf,
                 cost, k):
    """Every robot's TeamBots move, in index order (see the module docstring), written as
    the velocities of its kinematic body (``set_buf``: pymunk.batch's records); fuel burn
    and displayed signals; the pucks' velocities: a moving puck's along its heading (a new
    one, from ``u``, every period and after a touch), a stationary one's what the last
    contact solve gave it while a robot pushes it (pymunk applies a solved velocity in the
    next step) and zero otherwise.  ``robots``, ``pucks``: :data:`ROBOT_ARRAYS`,
    :data:`PUCK_ARRAYS`; ``grid``: the neighbour grid's heads and links; ``cost``:
    :data:`COST`."""
    pose, body, robot_vel, robot_rows = robots[R_POSE], robots[R_BODY], robots[R_VEL], robots[R_ROWS]
    fuel, fuel_spent, signal, method = (robots[R_FUEL], robots[R_FUEL_SPENT], robots[R_SIGNAL],
                                        robots[R_METHOD])
    puck_moving, puck_state, puck_heading, u = (pucks[P_MOVING], pucks[P_STATE], pucks[P_HEADING],
                                                pucks[P_U])
    touched, pushed, puck_vel, puck_rows = pucks[P_TOUCHED], pucks[P_PUSHED], pucks[P_VEL], pucks[P_ROWS]
    grid_head, grid_next = grid
    coord_rates, motion_rate, limited = cost[C_COORD_RATES], cost[C_MOTION_RATE], cost[C_LIMITED]
    vel, omg = _SVEL, _SOMG
    radius, arena, max_speed, max_turn, dt = k[K_RADIUS], k[K_ARENA], k[K_MAX_SPEED], k[K_MAX_TURN], k[K_DT]
    cell, nc, puck_speed = k[K_CELL], int(k[K_NC]), k[K_PUCK_SPEED]
    two_r2 = 4.0 * radius * radius
    limit = max_turn * dt
    _build_grid(pose, grid_head, grid_next, cell, nc)
    for i in range(pose.shape[0]):
        x, y, th = pose[i, 0], pose[i, 1], pose[i, 2]
        speed = w = 0.0
        signal[i] = 0.0
        method[i] = -1
        if fuel[i] > 0.0 or not limited:
            speed = min(max(v_cmd[i], 0.0), max_speed)
            w = w_cmd[i]
            signal[i] = signal_cmd[i]
            method[i] = method_cmd[i]
            if limited:
                burn = motion_rate * speed * dt + coord_rates[method[i]] * dt
                burn = min(burn, fuel[i])
                fuel[i] -= burn
                fuel_spent[i] += burn
        nx, ny, nth = x, y, th
        if speed > 0.0 or w != 0.0:
            want = _wrap(th + w * dt)  # the wanted heading
            nth = _wrap(th + _turn(th, want, limit))  # the turret
            reverse = abs(_wrap(want - body[i])) > math.pi / 2
            target = _wrap(want + math.pi) if reverse else want
            body[i] = _wrap(body[i] + _turn(body[i], target, limit))
            step = -speed * dt if reverse else speed * dt
            sx, sy = step * math.cos(body[i]), step * math.sin(body[i])
            px, py = x + sx, y + sy
            if px + radius > arena:  # walls clamp the position and drop that component
                x, sx = arena - radius, 0.0
            elif px - radius < 0.0:
                x, sx = radius, 0.0
            if py + radius > arena:
                y, sy = arena - radius, 0.0
            elif py - radius < 0.0:
                y, sy = radius, 0.0
            px, py = x + sx, y + sy
            ok = True
            cx = min(max(int(pose[i, 0] / cell), 0), nc - 1)
            cy = min(max(int(pose[i, 1] / cell), 0), nc - 1)
            for gy in range(max(cy - 1, 0), min(cy + 2, nc)):
                for gx in range(max(cx - 1, 0), min(cx + 2, nc)):
                    j = grid_head[gy * nc + gx]
                    while j >= 0 and ok:
                        if j != i:
                            dx, dy = px - pose[j, 0], py - pose[j, 1]
                            if dx * dx + dy * dy < two_r2:
                                ok = False
                        j = grid_next[j]
            if ok:
                nx, ny = px, py
            else:
                nx, ny = x, y
        # the kinematic body's velocities, and where pymunk will put it (p + v * dt)
        vx, vy, om = (nx - pose[i, 0]) / dt, (ny - pose[i, 1]) / dt, _wrap(nth - th) / dt
        r = robot_rows[i]
        set_buf[r, vel], set_buf[r, vel + 1], set_buf[r, omg] = vx, vy, om
        robot_vel[i, 0], robot_vel[i, 1], robot_vel[i, 2] = vx, vy, om
        pose[i, 0], pose[i, 1], pose[i, 2] = pose[i, 0] + vx * dt, pose[i, 1] + vy * dt, th + om * dt
    for p in range(puck_heading.shape[0]):
        r = puck_rows[p]
        set_buf[r, vel] = set_buf[r, vel + 1] = set_buf[r, omg] = 0.0
        if puck_state[p] == 0:
            if puck_moving[p]:
                if turn_all or touched[p]:
                    puck_heading[p] = (2.0 * u[p] - 1.0) * math.pi
                set_buf[r, vel] = puck_speed * math.cos(puck_heading[p])
                set_buf[r, vel + 1] = puck_speed * math.sin(puck_heading[p])
            elif pushed[p]:
                set_buf[r, vel], set_buf[r, vel + 1] = puck_vel[p, 0], puck_vel[p, 1]
        touched[p] = pushed[p] = False


@njit(cache=True)
def _puck_velocities(rec, puck_rows, puck_vel, width, at_vel):
    """The pucks' velocities out of the pymunk.batch records read after the step."""
    for p in range(puck_rows.shape[0]):
        r = puck_rows[p] * width
        puck_vel[p, 0], puck_vel[p, 1] = rec[r + at_vel], rec[r + at_vel + 1]


@njit(cache=True)
def _touching(robots, pucks, grid, k):
    """After the step: which free pucks touch a robot's rim (``pushed``), and which moving
    ones touch a wall or a robot (``touched``: a new heading next tick).  The grid is the
    one this tick's move was built on; no robot moved more than one step from it."""
    pose, puck_pos, puck_moving, puck_state = (robots[R_POSE], pucks[P_POS], pucks[P_MOVING],
                                               pucks[P_STATE])
    touched, pushed = pucks[P_TOUCHED], pucks[P_PUSHED]
    grid_head, grid_next = grid
    radius, arena, cell, nc = k[K_RADIUS], k[K_ARENA], k[K_CELL], int(k[K_NC])
    puck_r, tol = k[K_PUCK_RADIUS], k[K_TOUCH]
    reach2 = (radius + tol) * (radius + tol)
    for p in range(puck_pos.shape[0]):
        if puck_state[p] != 0:
            continue
        x, y = puck_pos[p, 0], puck_pos[p, 1]
        if puck_moving[p] and (x < puck_r + tol or x > arena - puck_r - tol
                               or y < puck_r + tol or y > arena - puck_r - tol):
            touched[p] = True
        cx = min(max(int(x / cell), 0), nc - 1)
        cy = min(max(int(y / cell), 0), nc - 1)
        for gy in range(max(cy - 1, 0), min(cy + 2, nc)):
            for gx in range(max(cx - 1, 0), min(cx + 2, nc)):
                j = grid_head[gy * nc + gx]
                while j >= 0:
                    dx, dy = x - pose[j, 0], y - pose[j, 1]
                    if dx * dx + dy * dy < reach2:
                        pushed[p] = True
                        touched[p] = touched[p] or puck_moving[p]
                    j = grid_next[j]
