"""Robots on several hosts, the ROS shell (the protocol and its checks: :mod:`ei_sim.hosts`;
how to run it: docs/hosts.md).

* :class:`TrialHostNode` runs in the launcher's process beside the simulator when some
  robots run elsewhere (``ei-forage launch --remote-robots``): it announces the trial on
  ``/trial/config`` (latched), answers the robot hosts' join requests, and beats on
  ``/trial/heartbeat`` twice a second so that a robot host can tell a silent simulator
  from a slow one.  :func:`wait_for_hosts` is the launcher's join phase.
* :func:`run_robot_host` is ``ei-forage robots``: one process, one executor, the robot
  nodes of the ids it was given, made from the config and seed the simulator announced.
  It exits 0 when the trial is over, 2 when refused (with the reason, on one line), 1
  when the simulator cannot be heard for ``sim_timeout_s`` (never reached, or lost), 130
  on a signal.
"""

from __future__ import annotations

import os
import secrets
import socket
import sys
import time
from typing import Callable

from rclpy.node import Node

from ei_msgs_py import codecs, topics
from ei_msgs_py.qos import HEARTBEAT, HOSTS, LATCHED, to_rclpy

from ei_coordination.ros.parameters import NODE_OPTIONS, config_json
from ei_coordination.ros.process import steady_clock
from ei_sim import hosts as proto

__all__ = ["RobotHostNode", "TrialHostNode", "linger_for_hosts", "run_robot_host",
           "wait_for_hosts"]

HEARTBEAT_S = 0.5
LINGER_S = 3.0  # the launcher, after the trial: time the robot hosts get to see its end


def _host_label() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def _say(text: str) -> None:
    print(f"ei-forage: {text}", file=sys.stderr, flush=True)


# ------------------------------------------------------------ the simulator's host


class TrialHostNode(Node):
    """The simulator's host: the trial announced, join requests answered."""

    def __init__(self, cfg, seed: int, run_token: int, remote: list[int], *, context=None,
                 verbose: bool = False):
        super().__init__(topics.TRIAL_HOST_NODE, context=context, **NODE_OPTIONS)
        self.book = proto.JoinBook(cfg.robots, list(remote), version=proto.PROJECT_VERSION)
        self.announcement = proto.TrialAnnouncement(
            version=proto.PROJECT_VERSION, config=config_json(cfg), seed=int(seed),
            run_token=int(run_token), remote=list(remote))
        self.verbose = verbose
        self.dropped = 0
        self.refused: list[str] = []  # the one-line reasons, as printed
        string_t = topics.message_class(topics.STRING_TYPE)
        self.config_pub = self.create_publisher(string_t, topics.TRIAL_CONFIG, to_rclpy(LATCHED))
        self.heartbeat_pub = self.create_publisher(string_t, topics.TRIAL_HEARTBEAT,
                                                   to_rclpy(HEARTBEAT))
        self.join_sub = self.create_subscription(string_t, topics.TRIAL_JOIN, self._on_join,
                                                 to_rclpy(HOSTS), raw=True)
        self._beats = 0
        self._timer = self.create_timer(HEARTBEAT_S, self._beat, clock=steady_clock())
        self._publish()

    def _publish(self) -> None:
        a = self.announcement
        self.announcement = proto.TrialAnnouncement(
            version=a.version, config=a.config, seed=a.seed, run_token=a.run_token,
            remote=a.remote, replies=dict(self.book.replies), state=a.state)
        self.config_pub.publish(codecs.encode_string(self.announcement.to_json()))

    def _beat(self) -> None:
        self._beats += 1
        self.heartbeat_pub.publish(codecs.encode_string(str(self._beats)))

    def _on_join(self, data: bytes) -> None:
        try:
            req = proto.JoinRequest.from_json(codecs.decode_string(data))
        except (codecs.CodecError, ValueError) as e:
            self.dropped += 1
            if self.dropped == 1:
                self.get_logger().warning(f"dropped a join request: {e}")
            return
        if req.nonce in self.book.replies:
            return  # answered already (the same request delivered again)
        ok, reason = self.book.request(req)
        if ok:
            if self.verbose:
                _say(f"robot host {req.host} joined with robots {proto.format_ids(req.ids)}")
        else:
            line = (f"refused robot host {req.host} asking for robots "
                    f"{proto.format_ids(req.ids) or 'none'}: {reason}")
            self.refused.append(line)
            _say(f"warning: {line}")
        self._publish()

    def set_state(self, state: str) -> None:
        a = self.announcement
        self.announcement = proto.TrialAnnouncement(
            version=a.version, config=a.config, seed=a.seed, run_token=a.run_token,
            remote=a.remote, replies=a.replies, state=state)
        self._publish()

    def hosts_present(self) -> int:
        """Robot hosts still in the graph (their join writers)."""
        return self.count_publishers(topics.TRIAL_JOIN)


def wait_for_hosts(proc, host: TrialHostNode, timeout_s: float,
                   failed: Callable[[], bool] = lambda: False) -> list[int]:
    """Spin until every remote robot has a host, a signal, ``failed()`` or the timeout;
    the ids still missing (empty: all joined)."""
    from ei_coordination.ros.process import spin_until

    spin_until(proc.executor, lambda: host.book.complete or bool(proc.stop) or failed(),
               timeout=timeout_s, context=proc.context, step=0.1)
    return host.book.missing


def linger_for_hosts(proc, host: TrialHostNode, state: str, timeout_s: float = LINGER_S) -> None:
    """The run is over (``state``: over or aborted): say so and spin until the robot hosts
    left (they see the end and exit) or ``timeout_s``."""
    from ei_coordination.ros.process import spin_until

    host.set_state(state)
    spin_until(proc.executor, lambda: bool(proc.stop) or host.hosts_present() == 0,
               timeout=timeout_s, context=proc.context, step=0.1)


# ------------------------------------------------------------ a robot host


class RobotHostNode(Node):
    """A robot host's own node: asks to join, hears the trial, its heartbeat and its end."""

    def __init__(self, ids: list[int], *, context=None):
        self.nonce = secrets.token_hex(8)
        super().__init__(f"robot_host_{self.nonce}", context=context, **NODE_OPTIONS)
        self.ids = list(ids)
        self.request = proto.JoinRequest(nonce=self.nonce, version=proto.PROJECT_VERSION,
                                         ids=self.ids, host=_host_label())
        self.announcement: proto.TrialAnnouncement | None = None
        self.summary_seen = False
        self.heard = time.monotonic()  # the last time the simulator's host was heard
        self.dropped = 0
        string_t = topics.message_class(topics.STRING_TYPE)
        self.join_pub = self.create_publisher(string_t, topics.TRIAL_JOIN, to_rclpy(HOSTS))
        self.config_sub = self.create_subscription(string_t, topics.TRIAL_CONFIG, self._on_config,
                                                   to_rclpy(LATCHED), raw=True)
        self.heartbeat_sub = self.create_subscription(string_t, topics.TRIAL_HEARTBEAT,
                                                      self._on_heartbeat, to_rclpy(HEARTBEAT),
                                                      raw=True)
        self.summary_sub = self.create_subscription(string_t, topics.SUMMARY, self._on_summary,
                                                    to_rclpy(LATCHED), raw=True)
        self.join_pub.publish(codecs.encode_string(self.request.to_json()))

    def _on_config(self, data: bytes) -> None:
        try:
            self.announcement = proto.TrialAnnouncement.from_json(codecs.decode_string(data))
        except (codecs.CodecError, ValueError) as e:
            self.dropped += 1
            if self.dropped == 1:
                self.get_logger().warning(f"dropped a trial announcement: {e}")
            return
        self.heard = time.monotonic()

    def _on_heartbeat(self, data: bytes) -> None:
        self.heard = time.monotonic()

    def _on_summary(self, data: bytes) -> None:
        self.summary_seen = True
        self.heard = time.monotonic()

    def reply(self) -> tuple[list[int] | None, str | None]:
        if self.announcement is None:
            return None, None
        return self.announcement.reply_to(self.nonce)

    @property
    def state(self) -> str | None:
        return None if self.announcement is None else self.announcement.state


def run_robot_host(ids: list[int], domain_id: int, *, peers: list[str] | None = None,
                   sim_timeout_s: float = 30.0, executor: str = "events",
                   sim_time: bool = True, verbose: bool = False) -> int:
    """``ei-forage robots``: the exit status (0 over, 1 simulator lost, 2 refused, 130 signal)."""
    from rclpy.parameter import Parameter

    from ei_coordination.config import ConfigError
    from ei_coordination.ros.process import RosProcess, share_sim_clock
    from ei_coordination.ros.robot_node import RobotNode

    from ei_sim.ros.dds import DISCOVERY_VARIABLES, adopt_profile, network_env, shm_cleanup

    env = network_env(domain_id, peers)
    adopt_profile(env)
    say = _say if verbose else (lambda text: None)
    where = f"domain {domain_id}" + (f", peers {','.join(peers)}" if peers else ", subnet")
    with shm_cleanup(), RosProcess("ei-forage robots", domain_id=domain_id, executor=executor,
                                   init_env={k: env.get(k) for k in DISCOVERY_VARIABLES}) as proc:
        me = proc.add(RobotHostNode(ids, context=proc.context))
        say(f"{where}: asking the simulator for robots {proto.format_ids(ids)}")

        def silent() -> bool:
            return time.monotonic() - me.heard > sim_timeout_s

        proc.spin(lambda: me.reply() != (None, None) or me.state == "aborted" or silent(),
                  step=0.1)
        if proc.stop:
            return 130
        accepted, refused = me.reply()
        if refused is not None:
            _say(f"error: the simulator refused robots {proto.format_ids(ids)}: {refused}")
            return 2
        if accepted is None:
            if me.state == "aborted":
                _say("error: the simulator gave up before every robot host joined")
            elif me.announcement is None:
                _say(f"error: no simulator heard within {sim_timeout_s:g} s ({where}); is "
                     "`ei-forage launch --remote-robots` running there, reachable, with the "
                     "same domain id?")
            else:
                _say(f"error: the simulator went silent for {sim_timeout_s:g} s before it answered")
            return 1
        a = me.announcement
        params = [Parameter("config", value=a.config), Parameter("seed", value=a.seed),
                  Parameter("run_token", value=a.run_token),
                  Parameter("use_sim_time", value=bool(sim_time))]
        try:
            robots = [proc.add(RobotNode(i, parameter_overrides=params, context=proc.context))
                      for i in accepted]
        except ConfigError as e:
            _say(f"error: the simulator's trial config is not usable here: {e}")
            return 2
        share_sim_clock(robots)  # one /clock subscription for this host's robots
        say(f"joined: running robots {proto.format_ids(accepted)}")
        me.heard = time.monotonic()
        ended = lambda: all(r.finished for r in robots)  # noqa: E731
        proc.spin(lambda: me.summary_seen or me.state in ("over", "aborted") or silent()
                  or (ended() and time.monotonic() - me.heard > 2.0), step=0.1)
        if proc.stop:
            return 130
        if me.state == "aborted":
            _say("error: the simulator gave up before every robot host joined")
            return 1
        if me.summary_seen or me.state == "over" or ended():
            if not ended():
                dead = [r.robot_id for r in robots if not r.finished]
                _say(f"warning: the trial ended without robots {proto.format_ids(dead)} "
                     "(the simulator declared them dead)")
            say("the trial is over")
            return 0
        _say(f"error: lost the simulator: nothing heard for {sim_timeout_s:g} s ({where}); "
             "giving up")
        return 1
