#!/usr/bin/env python3
"""The hand-written CDR codecs (``ei_msgs_py.codecs``) against the generated message
classes + ``rclpy.serialization``, message by message (issue 13, step 7).

For every message the ROS graph sends, one realistic instance (a 39-robot world of the
default configuration, run for a while so robots see pucks and each other):

* **ours encode**: the project's hand-written encoder, as the nodes call it (the
  observation: one ``encode_observations`` call for the whole batch divided by the batch
  size, which is how ``sim_node`` encodes them; telemetry: ``encode_float64_array`` of
  the table, the part a generated class would replace; the string: the hand-written CDR
  ``encode_string`` had before issue 13 step 7, now it is rclpy's, the same bytes);
* **rclpy encode**: building the generated message (``std_msgs.msg.Float64MultiArray``,
  ``geometry_msgs.msg.TwistStamped`` / ``PoseArray``, ``rosgraph_msgs.msg.Clock``,
  ``std_msgs.msg.String``, ``visualization_msgs.msg.MarkerArray``) from the same inputs,
  then ``serialize_message``.  Inputs that need gathering (an observation's values, the
  telemetry table) are gathered beforehand, which favours rclpy;
* **ours decode**: the project's decoder (the observation's and the command's include
  their validity checks and, for the observation, building the ``Observation`` batch --
  the "values only" row is the same message without them, the wire part alone;
  the marker array has no decoder, only ``marker_array_stamp_ns``, what the recorder
  reads);
* **rclpy decode**: ``deserialize_message`` plus reading the same values out (numpy
  arrays where ours returns arrays, no validity checks: favours rclpy);
* **bytes equal**: whether ours and ``serialize_message`` give identical bytes; where
  not, whether they differ only in padding bytes (rclpy does not zero them) -- i.e.
  both deserialize to equal messages.

Times are the best of ``--repeat`` timeit runs, each of enough calls to last about
0.2 s, in microseconds per message.  Kilted's generated classes validate fields only
when ``ROS_PYTHON_CHECK_FIELDS=1``; the script refuses to run with it set unless
``--allow-check-fields`` is given (the table's default is the unchecked, faster path).

Usage (the venv's interpreter: rclpy's wheels re-exec it to set LD_LIBRARY_PATH)::

    .venv/bin/python scripts/bench_codecs.py [--repeat 7] [--markdown]
"""

from __future__ import annotations

import argparse
import array
import json
import os
import platform
import sys
import time
import timeit
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
for sub in ("ei_msgs_py", "ei_ros", "ei_coordination", "ei_sim"):
    p = str(ROOT / "src" / sub)
    if p not in sys.path:
        sys.path.insert(0, p)

import numpy as np  # noqa: E402


def _best_us(fn, repeat: int) -> float:
    t = timeit.Timer(fn)
    number, took = t.autorange()  # enough calls for >= 0.2 s
    number = max(1, int(number * 0.2 / max(took, 1e-9)))
    return min(t.repeat(repeat=repeat, number=number)) / number * 1e6


def _farray(values) -> array.array:
    a = array.array("d")
    a.frombytes(np.ascontiguousarray(values, dtype="<f8").tobytes())
    return a


def build_cases():
    """[(name, ours_enc, rclpy_enc, ours_dec, rclpy_dec, per-tick note)]"""
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import (Point, Pose, PoseArray, Quaternion, Twist, TwistStamped,
                                   Vector3)
    from rclpy.serialization import deserialize_message, serialize_message
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import ColorRGBA, Float64MultiArray, Header, MultiArrayDimension, \
        MultiArrayLayout, String
    from visualization_msgs.msg import Marker, MarkerArray

    from ei_coordination.config import TrialConfig
    from ei_msgs_py import codecs, topics
    from ei_msgs_py.codecs.cdr import Cdr
    from ei_msgs_py.codecs.robot import _obs_values
    from ei_msgs_py.records import ConflictEvent, Method
    from ei_sim.world.runner import build

    cfg = TrialConfig(robots=39, duration_s=60.0).validate()
    world, sensors, ctrl, batch = build(cfg, 3)
    for _ in range(150):
        obs = sensors.observe(world)
        cmd, _ = ctrl.step(obs, batch)
        world.step(cmd)
    obs = sensors.observe(world)
    cmd, _ = ctrl.step(obs, batch)
    period = codecs.dt_ns(cfg.world.dt)
    stamp = world.tick * period
    sec, nsec = divmod(stamp, 1_000_000_000)
    # the robot that sees the most of the others and the pucks, for a message of size
    k = obs.puck_mask.sum(axis=1)
    l_ = obs.robot_mask.sum(axis=1)
    row = int(np.argmax(k + l_))
    n = obs.size
    cases = []

    def rheader(frame: str) -> Header:
        return Header(stamp=Time(sec=sec, nanosec=nsec), frame_id=frame)

    # ---------------------------------------------------------------- observation
    obs_bytes = codecs.encode_observations(obs, rows=[row])[0]
    obs_values = np.frombuffer(obs_bytes, dtype="<f8", offset=codecs.OBS_DATA_OFFSET).copy()
    m = obs_values.size

    def obs_rclpy_enc():
        msg = Float64MultiArray(layout=MultiArrayLayout(
            dim=[MultiArrayDimension(label=codecs.OBSERVATION_LABEL, size=m, stride=m)],
            data_offset=0), data=_farray(obs_values))
        return serialize_message(msg)

    def obs_rclpy_dec(data):
        msg = deserialize_message(data, Float64MultiArray)
        return msg.layout.dim[0].label, np.frombuffer(msg.data, dtype=np.float64).copy()

    cases.append((f"observation (K={int(k[row])}, L={int(l_[row])}, {m} values)",
                  lambda: codecs.encode_observations(obs), n,
                  obs_rclpy_enc, lambda: codecs.decode_observation(obs_bytes),
                  lambda: obs_rclpy_dec(obs_bytes), obs_bytes, obs_rclpy_enc(),
                  Float64MultiArray, "39 per tick"))
    # the same decode without the checks and the Observation batch: the wire part only,
    # what the rclpy column does
    cases.append(("observation, values only (decode)", lambda: codecs.encode_observations(obs),
                  n, obs_rclpy_enc, lambda: _obs_values(obs_bytes).copy(),
                  lambda: obs_rclpy_dec(obs_bytes), obs_bytes, obs_rclpy_enc(),
                  Float64MultiArray, "39 per tick"))

    # -------------------------------------------------------------------- command
    frame = topics.robot_frame(row)
    cmd_bytes = codecs.encode_command(cmd, row, stamp, frame)
    grip = float((1 if cmd.grasp[row] else 0) | (2 if cmd.drop[row] else 0))

    def cmd_rclpy_enc():
        msg = TwistStamped(header=rheader(frame), twist=Twist(
            linear=Vector3(x=float(cmd.v[row]), y=0.0, z=grip),
            angular=Vector3(x=float(cmd.signal[row]), y=float(cmd.method[row]),
                            z=float(cmd.w[row]))))
        return serialize_message(msg)

    def cmd_rclpy_dec(data):
        msg = deserialize_message(data, TwistStamped)
        t, tw = msg.header.stamp, msg.twist
        return (t.sec * 1_000_000_000 + t.nanosec, tw.linear.x, tw.angular.z, tw.linear.z,
                tw.angular.x, tw.angular.y)

    cases.append(("command (TwistStamped)", lambda: codecs.encode_command(cmd, row, stamp, frame),
                  1, cmd_rclpy_enc, lambda: codecs.decode_command(cmd_bytes),
                  lambda: cmd_rclpy_dec(cmd_bytes), cmd_bytes, cmd_rclpy_enc(), TwistStamped,
                  "39 per tick"))

    # ------------------------------------------------------------------ telemetry
    def ev(i, method, q):
        return ConflictEvent(robot=row, index=i, method=method, other=3, start_tick=10 + i,
                             active_end_tick=14 + i, next_start_tick=30 + i, fuel=1.25,
                             c=0.125, dt=0.1, ei=0.3 + i, reward=-(0.3 + i), q=q,
                             selector="ei")
    q = {"noise": -0.1, "aggression": 0.0, "repel": -0.4}
    evs = [ev(0, Method.REPEL, q), ev(1, Method.NOISE, q), ev(2, Method.AGGRESSION, q)]
    tel_bytes = codecs.encode_telemetry(row, world.tick, evs, total=9, selector="ei")
    tel_dims, tel_off, tel_vals = codecs.decode_float64_array(tel_bytes)
    tel_vals = tel_vals.copy()

    def tel_rclpy_enc():
        msg = Float64MultiArray(layout=MultiArrayLayout(
            dim=[MultiArrayDimension(label=a, size=b, stride=c) for a, b, c in tel_dims],
            data_offset=tel_off), data=_farray(tel_vals))
        return serialize_message(msg)

    def tel_rclpy_dec(data):
        msg = deserialize_message(data, Float64MultiArray)
        return ([(d.label, d.size, d.stride) for d in msg.layout.dim], msg.layout.data_offset,
                np.frombuffer(msg.data, dtype=np.float64))

    cases.append((f"telemetry ({len(evs)} events, {tel_vals.size} values)",
                  lambda: codecs.encode_float64_array(tel_vals, tel_dims, tel_off), 1,
                  tel_rclpy_enc, lambda: codecs.decode_float64_array(tel_bytes),
                  lambda: tel_rclpy_dec(tel_bytes), tel_bytes, tel_rclpy_enc(),
                  Float64MultiArray, "when events close (a few per tick)"))

    # ---------------------------------------------------------------------- clock
    clk_bytes = codecs.encode_clock(stamp)

    def clk_rclpy_enc():
        return serialize_message(Clock(clock=Time(sec=sec, nanosec=nsec)))

    def clk_rclpy_dec(data):
        c = deserialize_message(data, Clock).clock
        return c.sec * 1_000_000_000 + c.nanosec

    cases.append(("clock", lambda: codecs.encode_clock(stamp), 1, clk_rclpy_enc,
                  lambda: codecs.decode_clock(clk_bytes), lambda: clk_rclpy_dec(clk_bytes),
                  clk_bytes, clk_rclpy_enc(), Clock, "1 per tick"))

    # --------------------------------------------------------------------- string
    text = json.dumps({"robots": 39, "selector": "ei", "pucks_delivered": 37,
                       "conflicts": 1234, "fuel_spent": 812.5, "dead": 0,
                       "methods": {"noise": 400, "aggression": 500, "repel": 334},
                       "checkpoints": [[300.0, 12], [600.0, 25], [1200.0, 37]]},
                      sort_keys=True)
    def hand_string(t: str) -> bytes:  # the hand-written encoder encode_string was
        c = Cdr()
        c.string(t)
        return c.bytes()

    str_bytes = hand_string(text)
    assert codecs.encode_string(text) == str_bytes
    cases.append((f"string ({len(text)} chars)", lambda: hand_string(text), 1,
                  lambda: serialize_message(String(data=text)),
                  lambda: codecs.decode_string(str_bytes),
                  lambda: deserialize_message(str_bytes, String).data, str_bytes,
                  serialize_message(String(data=text)), String, "once per run"))

    # ----------------------------------------------------------------- pose arrays
    def pose_rclpy_enc(xy, yaw, z):
        zz = np.zeros(len(xy)) if z is None else z
        qz = np.zeros(len(xy)) if yaw is None else np.sin(yaw / 2)
        qw = np.ones(len(xy)) if yaw is None else np.cos(yaw / 2)
        poses = [Pose(position=Point(x=a, y=b, z=c), orientation=Quaternion(z=d, w=e))
                 for a, b, c, d, e in zip(xy[:, 0].tolist(), xy[:, 1].tolist(), zz.tolist(),
                                          qz.tolist(), qw.tolist())]
        return serialize_message(PoseArray(header=rheader(topics.FRAME), poses=poses))

    def pose_rclpy_dec(data):
        msg = deserialize_message(data, PoseArray)
        t = msg.header.stamp
        arr = np.array([(p.position.x, p.position.y, p.position.z, p.orientation.x,
                         p.orientation.y, p.orientation.z, p.orientation.w)
                        for p in msg.poses]).reshape(-1, 7)
        return t.sec * 1_000_000_000 + t.nanosec, msg.header.frame_id, arr

    rpos, rth = world.robot_pos.copy(), world.robot_theta.copy()
    ppos, pz = world.puck_pos.copy(), world.puck_state.astype(float)
    rp_bytes = codecs.encode_pose_array(stamp, topics.FRAME, rpos, rth)
    pp_bytes = codecs.encode_pose_array(stamp, topics.FRAME, ppos, z=pz)
    cases.append((f"pose array ({len(rpos)} robots)",
                  lambda: codecs.encode_pose_array(stamp, topics.FRAME, rpos, rth), 1,
                  lambda: pose_rclpy_enc(rpos, rth, None),
                  lambda: codecs.decode_pose_array(rp_bytes), lambda: pose_rclpy_dec(rp_bytes),
                  rp_bytes, pose_rclpy_enc(rpos, rth, None), PoseArray, "1 per tick"))
    cases.append((f"pose array ({len(ppos)} pucks)",
                  lambda: codecs.encode_pose_array(stamp, topics.FRAME, ppos, z=pz), 1,
                  lambda: pose_rclpy_enc(ppos, None, pz),
                  lambda: codecs.decode_pose_array(pp_bytes), lambda: pose_rclpy_dec(pp_bytes),
                  pp_bytes, pose_rclpy_enc(ppos, None, pz), PoseArray, "1 per tick"))

    # --------------------------------------------------------------- marker array
    static = codecs.arena_markers(cfg.world.arena_size, world.home, cfg.world.home_radius)
    markers = static + codecs.robot_markers(
        world.robot_pos, world.robot_theta, world.method, world.alive, cfg.world.robot_radius,
        world.puck_pos, world.puck_state != 2, cfg.world.puck_radius)
    mk_bytes = codecs.encode_marker_array(markers, stamp, topics.FRAME)

    def mk_rclpy_enc():
        out = []
        for mk in markers:
            pts = [] if mk.points is None else [Point(x=a, y=b, z=c)
                                                 for a, b, c in mk.points.tolist()]
            cols = [] if mk.colors is None else [ColorRGBA(r=a, g=b, b=c, a=d)
                                                  for a, b, c, d in mk.colors.tolist()]
            px, py, pz_ = mk.position
            out.append(Marker(header=rheader(topics.FRAME), ns=mk.ns, id=mk.id, type=mk.type,
                              action=Marker.ADD,
                              pose=Pose(position=Point(x=px, y=py, z=pz_),
                                        orientation=Quaternion(w=1.0)),
                              scale=Vector3(x=mk.scale[0], y=mk.scale[1], z=mk.scale[2]),
                              color=ColorRGBA(r=mk.color[0], g=mk.color[1], b=mk.color[2],
                                              a=mk.color[3]),
                              points=pts, colors=cols, text=mk.text))
        return serialize_message(MarkerArray(markers=out))

    def mk_rclpy_dec(data):
        msg = deserialize_message(data, MarkerArray)
        if not msg.markers:
            return None
        t = msg.markers[0].header.stamp
        return t.sec * 1_000_000_000 + t.nanosec

    npts = sum(0 if mk.points is None else len(mk.points) for mk in markers)
    cases.append((f"marker array ({len(markers)} markers, {npts} points)",
                  lambda: codecs.encode_marker_array(markers, stamp, topics.FRAME), 1,
                  mk_rclpy_enc, lambda: codecs.marker_array_stamp_ns(mk_bytes),
                  lambda: mk_rclpy_dec(mk_bytes), mk_bytes, mk_rclpy_enc(), MarkerArray,
                  "every 5 ticks"))
    return cases, deserialize_message


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=7, help="timeit runs per figure (best kept)")
    ap.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    ap.add_argument("--allow-check-fields", action="store_true",
                    help="measure even with ROS_PYTHON_CHECK_FIELDS set")
    args = ap.parse_args(argv)
    check = os.environ.get("ROS_PYTHON_CHECK_FIELDS")
    if check is not None and not args.allow_check_fields:
        print("ROS_PYTHON_CHECK_FIELDS is set: unset it (the default) or pass "
              "--allow-check-fields", file=sys.stderr)
        return 2
    cases, deserialize_message = build_cases()
    load = os.getloadavg()
    print(f"# {time.strftime('%Y-%m-%d %H:%M')}  {platform.node()}  "
          f"{platform.processor() or platform.machine()}  {os.cpu_count()} cores  "
          f"load {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} (before)")
    print(f"# Python {platform.python_version()}, numpy {np.__version__}, "
          f"ROS_PYTHON_CHECK_FIELDS={'unset' if check is None else repr(check)}, "
          f"best of {args.repeat}, us per message")
    head = ("message", "ours enc", "rclpy enc", "ours dec", "rclpy dec", "enc x", "dec x",
            "bytes", "bytes equal", "rate")
    rows = []
    for (name, ours_enc, per, rclpy_enc, ours_dec, rclpy_dec, ours_b, theirs_b, cls,
         rate) in cases:
        oe = _best_us(ours_enc, args.repeat) / per
        re_ = _best_us(rclpy_enc, args.repeat)
        od = _best_us(ours_dec, args.repeat)
        rd = _best_us(rclpy_dec, args.repeat)
        if ours_b == theirs_b:
            eq = "yes"
        elif (len(ours_b) == len(theirs_b)
              and deserialize_message(ours_b, cls) == deserialize_message(theirs_b, cls)):
            eq = "no (padding only)"
        else:
            eq = "NO"
        rows.append((name, f"{oe:.2f}", f"{re_:.2f}", f"{od:.2f}", f"{rd:.2f}",
                     f"{re_ / oe:.1f}", f"{rd / od:.1f}", str(len(ours_b)), eq, rate))
    load = os.getloadavg()
    if args.markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + "|".join("---" for _ in head) + "|")
        for r in rows:
            print("| " + " | ".join(r) + " |")
    else:
        widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
        print("  ".join(h.ljust(w) for h, w in zip(head, widths)))
        for r in rows:
            print("  ".join(c.ljust(w) if i in (0, 8, 9) else c.rjust(w)
                            for i, (c, w) in enumerate(zip(r, widths))))
    print(f"# load {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} (after)")
    print("# enc x / dec x: rclpy time / ours (above 1: ours is faster)")
    return 0 if all(r[8] != "NO" for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
