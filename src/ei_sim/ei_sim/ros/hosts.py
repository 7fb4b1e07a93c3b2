"""Robots on several hosts, the ROS shell (the protocol and its checks: :mod:`ei_sim.hosts`;
how to run it: docs/hosts.md).

* :class:`TrialHostNode` runs in the launcher's process beside the simulator when some
  robots run elsewhere (``ei-forage launch --remote-robots``): it announces the trial on
  ``/trial/config`` (latched), answers the robot hosts' join requests, and beats on
  ``/trial/heartbeat`` twice a second so that a robot host can tell a silent simulator
  from a slow one.  :func:`wait_for_hosts` is the launcher's join phase.
* Nothing in the protocol hangs on one delivery: the announcement (with every answer so
  far) is sent again every :data:`REPEAT_S`, and a robot host that asked and has no
  answer asks again as often (a repeat is answered from the book, never twice).  Once,
  under load, one of four robot hosts started together never got the announcement that
  answered it and waited for the join timeout (docs/hosts.md, "Lost messages").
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
from ei_ros.process import steady_clock
from ei_sim import auth
from ei_sim import hosts as proto

__all__ = ["HostError", "RobotHostNode", "TrialHostNode", "linger_for_hosts", "run_robot_host",
           "wait_for_hosts"]

HEARTBEAT_S = 0.5
REPEAT_S = 2.0  # the announcement sent again, an unanswered join request asked again
LINGER_S = 3.0  # the launcher, after the trial: time the robot hosts get to see its end


def _host_label() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def _say(text: str) -> None:
    print(f"ei-forage: {text}", file=sys.stderr, flush=True)


class HostError(Exception):
    """A robot host that cannot go on: the one line for the user and the exit status
    (1: the simulator was lost, 2: refused, another key, a trial that is over); the
    command line prints it (``cli/robots.py``)."""

    def __init__(self, message: str, status: int):
        super().__init__(message)
        self.status = status


# ------------------------------------------------------------ the simulator's host


class TrialHostNode(Node):
    """The simulator's host: the trial announced, join requests answered.  With a key
    (:mod:`ei_sim.auth`) every message it sends is sealed and every request it takes
    verified; ``key=None`` is ``--insecure``."""

    def __init__(self, cfg, seed: int, run_token: int, remote: list[int], *, context=None,
                 verbose: bool = False, key: bytes | None = None):
        super().__init__(topics.TRIAL_HOST_NODE, context=context, **NODE_OPTIONS)
        self.book = proto.JoinBook(cfg.robots, list(remote), version=proto.PROJECT_VERSION)
        self.announcement = proto.TrialAnnouncement(
            version=proto.PROJECT_VERSION, config=config_json(cfg), seed=int(seed),
            run_token=int(run_token), remote=list(remote))
        self.verbose = verbose
        self.opener = auth.Opener(key, kinds=("join",))
        self._trial = auth.Sealer(key, "trial", "sim")
        self._beat_seal = auth.Sealer(key, "beat", "sim")
        self.malformed = 0  # sealed requests whose body is not a join request
        self.refused: list[str] = []  # the one-line reasons, as printed
        self.unauthenticated_hosts: list[str] = []  # what failed requests claimed to be
        string_t = topics.message_class(topics.STRING_TYPE)
        self.config_pub = self.create_publisher(string_t, topics.TRIAL_CONFIG, to_rclpy(LATCHED))
        self.heartbeat_pub = self.create_publisher(string_t, topics.TRIAL_HEARTBEAT,
                                                   to_rclpy(HEARTBEAT))
        self.join_sub = self.create_subscription(string_t, topics.TRIAL_JOIN, self._on_join,
                                                 to_rclpy(HOSTS), raw=True)
        self._beats = 0
        self._timer = self.create_timer(HEARTBEAT_S, self._beat, clock=steady_clock())
        self._publish()

    @property
    def dropped(self) -> int:
        return self.opener.total_dropped + self.malformed

    def dropped_by_reason(self) -> dict[str, int]:
        out = dict(self.opener.dropped)
        if self.malformed:
            out["malformed"] = out.get("malformed", 0) + self.malformed
        return out

    def _publish(self) -> None:
        a = self.announcement
        self.announcement = proto.TrialAnnouncement(
            version=a.version, config=a.config, seed=a.seed, run_token=a.run_token,
            remote=a.remote, replies=dict(self.book.replies), state=self.book.state)
        text = self._trial.seal(self.announcement.to_json(), a.run_token)
        self.config_pub.publish(codecs.encode_string(text))

    def _beat(self) -> None:
        self._beats += 1
        text = self._beat_seal.seal(str(self._beats), self.announcement.run_token)
        self.heartbeat_pub.publish(codecs.encode_string(text))
        if self._beats % round(REPEAT_S / HEARTBEAT_S) == 0:
            self._publish()  # for a host that missed the last one (the module's docstring)

    def _on_join(self, data: bytes) -> None:
        try:
            text = codecs.decode_string(data)
        except codecs.CodecError:
            self.malformed += 1
            return
        before = self.opener.dropped["unauthenticated"]
        env = self.opener.open(text, tokens={self.announcement.run_token})
        if env is None:
            if self.opener.dropped["unauthenticated"] > before:
                self._unauthenticated(text)
            return
        try:
            req = proto.JoinRequest.from_json(env.body)
            if req.nonce != env.sender:
                raise ValueError("sealed by another sender than it names")
        except ValueError:
            self.malformed += 1
            return
        if req.nonce in self.book.replies:
            return  # answered already (this host asked again, for this run)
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

    def _unauthenticated(self, text: str) -> None:
        """A join request of this run whose MAC fails: a host with another key or a
        stranger; what it claims to be is kept for the join timeout's line (and said at
        once with ``verbose``)."""
        try:
            host = proto.JoinRequest.from_json(auth.Envelope.from_json(text).body).host
        except ValueError:
            host = "?"
        host = host[:60] or "?"
        if host in self.unauthenticated_hosts or len(self.unauthenticated_hosts) >= 16:
            return
        self.unauthenticated_hosts.append(host)
        if self.verbose:
            _say(f"warning: a join request (claiming to be robot host {host}) failed "
                 "authentication: that host has another key than this one (--key-file), or "
                 "it is a stranger; ignored")

    def set_state(self, state: proto.TrialState | str) -> None:
        self.book.state = proto.TrialState(state)
        self._publish()

    def hosts_present(self) -> int:
        """Robot hosts still in the graph (their join writers)."""
        return self.count_publishers(topics.TRIAL_JOIN)


def wait_for_hosts(proc, host: TrialHostNode, timeout_s: float,
                   failed: Callable[[], bool] = lambda: False) -> list[int]:
    """Spin until every remote robot has a host, a signal, ``failed()`` or the timeout;
    the ids still missing (empty: all joined, and the trial announced as running)."""
    from ei_ros.process import spin_until

    spin_until(proc.executor, lambda: host.book.complete or bool(proc.stop) or failed(),
               timeout=timeout_s, context=proc.context, step=0.1)
    if host.book.complete:
        host.set_state(proto.TrialState.RUNNING)
    return host.book.missing


def linger_for_hosts(proc, host: TrialHostNode, state: proto.TrialState | str,
                     timeout_s: float = LINGER_S) -> None:
    """The run is over (``state``: over or aborted): say so and spin until the robot hosts
    left (they see the end and exit) or ``timeout_s``; a host that asks to join meanwhile
    is refused (the book is closed)."""
    from ei_ros.process import spin_until

    host.set_state(state)
    spin_until(proc.executor, lambda: bool(proc.stop) or host.hosts_present() == 0,
               timeout=timeout_s, context=proc.context, step=0.1)


# ------------------------------------------------------------ a robot host

MAX_RUNS_HEARD = 16  # run tokens a robot host keeps announcements of before it joins


class RobotHostNode(Node):
    """A robot host's own node: hears the trial, asks to join it, hears its heartbeat and
    its end.  It asks once for each run it hears announced (a stranger's replay of an
    earlier run's announcement cannot hold it: only the run that answers its nonce, which
    is fresh, is the one it joins)."""

    def __init__(self, ids: list[int], *, context=None, key: bytes | None = None):
        self.nonce = secrets.token_hex(8)
        super().__init__(f"robot_host_{self.nonce}", context=context, **NODE_OPTIONS)
        self.ids = list(ids)
        self.key = key
        self.request = proto.JoinRequest(nonce=self.nonce, version=proto.PROJECT_VERSION,
                                         ids=self.ids, host=_host_label())
        self.runs: dict[int, proto.TrialAnnouncement] = {}  # run token -> its announcement
        self.asked: set[int] = set()  # run tokens asked to join
        self.joined: int | None = None  # the run token that answered this host
        self.summary_seen = False
        self.heard = time.monotonic()  # the last time the simulator's host was heard
        self.unauthenticated = False  # an announcement failing its MAC was heard
        self.opener = auth.Opener(key, kinds=("trial", "beat"))
        self.malformed = 0
        self._join_seal = auth.Sealer(key, "join", self.nonce)
        string_t = topics.message_class(topics.STRING_TYPE)
        self.join_pub = self.create_publisher(string_t, topics.TRIAL_JOIN, to_rclpy(HOSTS))
        self.config_sub = self.create_subscription(string_t, topics.TRIAL_CONFIG, self._on_config,
                                                   to_rclpy(LATCHED), raw=True)
        self.heartbeat_sub = self.create_subscription(string_t, topics.TRIAL_HEARTBEAT,
                                                      self._on_heartbeat, to_rclpy(HEARTBEAT),
                                                      raw=True)
        self.summary_sub = self.create_subscription(string_t, topics.SUMMARY, self._on_summary,
                                                    to_rclpy(LATCHED), raw=True)
        self._repeat = self.create_timer(REPEAT_S, self._ask_again, clock=steady_clock())

    @property
    def dropped(self) -> int:
        return self.opener.total_dropped + self.malformed

    def _ask_again(self) -> None:
        """Before an answer: the request again, for every run heard and asked (its
        announcement verified), in case the first was lost; the simulator's host answers a
        repeat from its book.  Once answered, the timer stops itself."""
        if self.joined is not None:
            self._repeat.cancel()
            return
        for token in self.asked & set(self.runs):
            self._send_request(token)

    @property
    def announcement(self) -> proto.TrialAnnouncement | None:
        """The joined run's announcement (before that, the last one heard)."""
        if self.joined is not None:
            return self.runs[self.joined]
        return next(reversed(self.runs.values()), None)

    def _text(self, data: bytes) -> str | None:
        try:
            return codecs.decode_string(data)
        except codecs.CodecError:
            self.malformed += 1
            return None

    def _on_config(self, data: bytes) -> None:
        text = self._text(data)
        if text is None:
            return
        before = self.opener.dropped["unauthenticated"]
        tokens = {self.joined} if self.joined is not None else None
        env = self.opener.open(text, tokens=tokens)
        if env is None:
            if self.opener.dropped["unauthenticated"] > before:
                self._failed_announcement(text)
            return
        try:
            a = proto.TrialAnnouncement.from_json(env.body)
            if a.run_token != env.token:
                raise ValueError("run_token: differs from the envelope's")
        except ValueError:
            self.malformed += 1
            return
        if a.run_token not in self.runs and len(self.runs) >= MAX_RUNS_HEARD:
            del self.runs[next(iter(self.runs))]
        self.runs[a.run_token] = a
        self.heard = time.monotonic()
        if self.joined is None and a.reply_to(self.nonce) != (None, None):
            self.joined = a.run_token
        self._ask(a.run_token)

    def _failed_announcement(self, text: str) -> None:
        """An announcement whose MAC fails: asked anyway (sealed with this host's key, so
        that a simulator with another key can say so); remembered for the wrong-key line."""
        self.unauthenticated = True
        if self.joined is None:
            try:
                self._ask(auth.Envelope.from_json(text).token)
            except ValueError:
                pass

    def _ask(self, token: int) -> None:
        if token in self.asked or len(self.asked) >= MAX_RUNS_HEARD:
            return
        self.asked.add(token)
        self._send_request(token)

    def _send_request(self, token: int) -> None:
        text = self._join_seal.seal(self.request.to_json(), token)
        self.join_pub.publish(codecs.encode_string(text))

    def _on_heartbeat(self, data: bytes) -> None:
        text = self._text(data)
        if text is None:
            return
        tokens = {self.joined} if self.joined is not None else set(self.runs)
        if self.opener.open(text, tokens=tokens) is not None:
            self.heard = time.monotonic()

    def _on_summary(self, data: bytes) -> None:
        if self.key is None:  # --insecure: the summary ends the run too (it is not sealed)
            self.summary_seen = True
            self.heard = time.monotonic()

    def reply(self) -> tuple[list[int] | None, str | None]:
        if self.joined is None:
            return None, None
        return self.runs[self.joined].reply_to(self.nonce)

    @property
    def state(self) -> proto.TrialState | None:
        """The joined run's state (None before an answer)."""
        return None if self.joined is None else self.runs[self.joined].state

    def wrong_key(self) -> bool:
        """Announcements heard, and every one failed authentication.  Asked only when the
        host gives up (``--sim-timeout`` without a verified announcement): a stranger's
        forgeries look exactly like another key's announcements, so they must not end a
        host that is still waiting for a slow simulator."""
        return not self.runs and self.unauthenticated


def run_robot_host(ids: list[int], domain_id: int, *, key: bytes | None, peers: list[str] | None = None,
                   sim_timeout_s: float = 30.0, executor: str = "events",
                   sim_time: bool = True, verbose: bool = False) -> int:
    """``ei-forage robots``: the exit status (0 over, 130 signal); raises
    :class:`HostError` (status 1 simulator lost, 2 refused or another key).  ``key``: the
    run's shared key (None: ``--insecure``)."""
    from rclpy.parameter import Parameter

    from ei_coordination.config import ConfigError
    from ei_ros.process import RosProcess, share_sim_clock
    from ei_coordination.ros.robot_node import RobotNode

    from ei_ros.dds import DISCOVERY_VARIABLES, adopt_profile, network_env, shm_cleanup

    State = proto.TrialState
    env = network_env(domain_id, peers)
    adopt_profile(env)
    say = _say if verbose else (lambda text: None)
    where = f"domain {domain_id}" + (f", peers {','.join(peers)}" if peers else ", subnet")
    with shm_cleanup(), RosProcess("ei-forage robots", domain_id=domain_id, executor=executor,
                                   init_env={k: env.get(k) for k in DISCOVERY_VARIABLES}) as proc:
        me = proc.add(RobotHostNode(ids, context=proc.context, key=key))
        say(f"{where}: waiting for the simulator's trial, to ask for robots {proto.format_ids(ids)}")

        def silent() -> bool:
            return time.monotonic() - me.heard > sim_timeout_s

        proc.spin(lambda: me.reply() != (None, None) or silent(), step=0.1)
        if proc.stop:
            return 130
        accepted, refused = me.reply()
        if refused is not None:
            raise HostError(f"the simulator refused robots {proto.format_ids(ids)}: {refused}", 2)
        if accepted is None:
            _not_answered(me, sim_timeout_s, where)
        a = me.runs[me.joined]
        params = [Parameter("config", value=a.config), Parameter("seed", value=a.seed),
                  Parameter("run_token", value=a.run_token),
                  Parameter("use_sim_time", value=bool(sim_time))]
        try:
            robots = [proc.add(RobotNode(i, parameter_overrides=params, context=proc.context))
                      for i in accepted]
        except ConfigError as e:
            raise HostError(f"the simulator's trial config is not usable here: {e}", 2)
        share_sim_clock(robots)  # one /clock subscription for this host's robots
        say(f"joined: running robots {proto.format_ids(accepted)}")
        me.heard = time.monotonic()
        ended = lambda: all(r.finished for r in robots)  # noqa: E731
        proc.spin(lambda: me.summary_seen or me.state in (State.OVER, State.ABORTED) or silent()
                  or (ended() and time.monotonic() - me.heard > 2.0), step=0.1)
        if proc.stop:
            return 130
        _report_drops(me, robots)
        if me.state == State.ABORTED:
            raise HostError("the simulator gave up before every robot host joined", 1)
        if me.summary_seen or me.state == State.OVER or ended():
            if not ended():
                dead = [r.robot_id for r in robots if not r.finished]
                _say(f"warning: the trial ended without robots {proto.format_ids(dead)} "
                     "(the simulator declared them dead)")
            say("the trial is over")
            return 0
        raise HostError(f"lost the simulator: nothing heard for {sim_timeout_s:g} s ({where}); "
                        "giving up", 1)


def _not_answered(me: RobotHostNode, sim_timeout_s: float, where: str) -> None:
    """Raises the :class:`HostError` of a robot host the simulator never answered."""
    if me.wrong_key():
        raise HostError(f"no simulator heard within {sim_timeout_s:g} s whose trial "
                        "announcements verify: those heard fail authentication (this host's "
                        "key (--key-file) is not the simulator's, or a stranger forges them); "
                        "use the same key file on every host of the run", 2)
    a = me.announcement
    if a is not None and a.state == proto.TrialState.OVER:
        raise HostError("the trial is over: it ended before this host could join; start a new "
                        "run", 2)
    if a is None:
        raise HostError(f"no simulator heard within {sim_timeout_s:g} s ({where}); is "
                        "`ei-forage launch --remote-robots` running there, reachable, with the "
                        "same domain id and key?", 1)
    raise HostError(f"the simulator went silent for {sim_timeout_s:g} s before it answered", 1)


def _report_drops(me: RobotHostNode, robots) -> None:
    """One warning line for what this host dropped: protocol messages (not authentic, of
    another run, replayed) and its robots' observations (malformed, of another run)."""
    parts = [f"{why} {n}" for why, n in sorted(me.opener.dropped.items())]
    if me.malformed:
        parts.append(f"malformed {me.malformed}")
    obs = sum(getattr(r, "dropped", 0) for r in robots)
    if obs:
        parts.append(f"observations {obs}")
    if parts:
        _say("warning: dropped (not applied): " + ", ".join(parts))
