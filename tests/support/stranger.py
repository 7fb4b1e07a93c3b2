"""A hostile neighbour on a run's DDS domain, for the authentication tests: for SECONDS it
publishes junk and forged heartbeats (``String("junk N")``, envelopes with a MAC under
another key), forged join requests for IDS (a bare request with no MAC, as today's main
took, and a sealed one under another key), forged announcements, and it replays every
message it hears on ``/trial/join``, ``/trial/heartbeat`` and ``/trial/config`` a second
later, again and again.  It prints, at the end (after SECONDS, or at SIGTERM, whichever is
first), how many messages it sent of each kind; on stderr, whenever a round of forgeries
reached another number of matched subscribers on a topic, ``stranger: forged to N other
subscribers of TOPIC`` (its own subscription not counted).
Discovery comes from the environment.  ``stranger.py SECONDS IDS``; ``stranger.py SECONDS
IDS observations`` publishes instead malformed observations to robots IDS, 20 a second."""

from __future__ import annotations

import json
import secrets
import signal
import sys
import time


def _until(seconds: float):
    """A predicate, true until SECONDS have passed or SIGTERM came (the test is done with
    the stranger)."""
    stopped = []
    signal.signal(signal.SIGTERM, lambda *_: stopped.append(True))
    end = time.monotonic() + seconds
    return lambda: time.monotonic() < end and not stopped


def junk_observations(seconds: float, ids: list[int]) -> int:
    import rclpy
    from std_msgs.msg import Float64MultiArray

    from ei_msgs_py import topics
    from ei_msgs_py.qos import STREAM, to_rclpy

    rclpy.init()
    node = rclpy.create_node(f"stranger_obs_{secrets.token_hex(4)}")
    pubs = [node.create_publisher(Float64MultiArray, topics.observation(i), to_rclpy(STREAM))
            for i in ids]
    sent = [0]

    def junk() -> None:
        for p in pubs:
            p.publish(Float64MultiArray(data=[1.0, 2.0, 3.0]))
            sent[0] += 1

    node.create_timer(0.05, junk)
    running = _until(seconds)
    while running():
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps({"observations": sent[0]}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def main() -> int:
    if len(sys.argv) > 3 and sys.argv[3] == "observations":
        return junk_observations(float(sys.argv[1]), [int(i) for i in sys.argv[2].split(",")])
    import rclpy
    from std_msgs.msg import String

    from ei_msgs_py import topics
    from ei_msgs_py.qos import HEARTBEAT, HOSTS, LATCHED, to_rclpy
    from ei_sim import auth
    from ei_sim.hosts import PROJECT_VERSION, JoinRequest, TrialAnnouncement

    seconds, ids = float(sys.argv[1]), [int(i) for i in sys.argv[2].split(",")]
    other_key = secrets.token_bytes(auth.KEY_BYTES)
    rclpy.init()
    node = rclpy.create_node(f"stranger_{secrets.token_hex(4)}")
    pubs = {topics.TRIAL_JOIN: node.create_publisher(String, topics.TRIAL_JOIN, to_rclpy(HOSTS)),
            topics.TRIAL_HEARTBEAT: node.create_publisher(String, topics.TRIAL_HEARTBEAT,
                                                          to_rclpy(HEARTBEAT)),
            topics.TRIAL_CONFIG: node.create_publisher(String, topics.TRIAL_CONFIG,
                                                       to_rclpy(LATCHED)),
            topics.SUMMARY: node.create_publisher(String, topics.SUMMARY, to_rclpy(LATCHED))}
    heard: list[tuple[str, str]] = []
    mine: set[str] = set()  # what it published itself (heard back, never replayed)
    sent = {"junk": 0, "forged": 0, "replayed": 0}
    tokens: set[int] = set()

    def keep(topic: str):
        def cb(m) -> None:
            if len(heard) < 500 and m.data not in mine and m.data not in {d for _, d in heard}:
                heard.append((topic, m.data))
                try:
                    tokens.add(auth.Envelope.from_json(m.data).token)
                except ValueError:
                    pass
        return cb

    heard_qos = ((topics.TRIAL_JOIN, HOSTS), (topics.TRIAL_HEARTBEAT, HEARTBEAT),
                 (topics.TRIAL_CONFIG, LATCHED))
    heard_topics = {t for t, _ in heard_qos}
    subs = [node.create_subscription(String, t, keep(t), to_rclpy(q))  # noqa: F841
            for t, q in heard_qos]

    def publish(topic: str, data: str) -> None:
        mine.add(data)
        pubs[topic].publish(String(data=data))

    def forge() -> None:
        n = sent["junk"]
        publish(topics.TRIAL_HEARTBEAT, f"junk {n}")
        sent["junk"] += 1
        nonce = secrets.token_hex(8)
        bare = JoinRequest(nonce=nonce, version=PROJECT_VERSION, ids=ids, host="evil:1")
        publish(topics.TRIAL_JOIN, bare.to_json())
        publish(topics.SUMMARY, "{}")  # a fake end of the trial
        for token in sorted(tokens)[:4] or [0]:
            join = auth.Sealer(other_key, "join", nonce).seal(bare.to_json(), token)
            beat = auth.Sealer(other_key, "beat", "sim", counter=10**9 + n).seal(str(n), token)
            fake = TrialAnnouncement(version=PROJECT_VERSION, config="{}", seed=1,
                                     run_token=token, remote=ids, state="aborted")
            trial = auth.Sealer(other_key, "trial", "sim", counter=10**9 + n).seal(
                fake.to_json(), token)
            publish(topics.TRIAL_JOIN, join)
            publish(topics.TRIAL_HEARTBEAT, beat)
            publish(topics.TRIAL_CONFIG, trial)
            sent["forged"] += 3
        sent["forged"] += 1

    matched: dict[str, int] = {}

    def report_matches() -> None:
        """``stranger: forged to N other subscribers of TOPIC`` on stderr whenever a forge
        round reached another number of matched subscribers (its own subscription not
        counted): the tests wait for it (a robot host that has not matched the stranger
        yet cannot have dropped its messages)."""
        for topic, pub in pubs.items():
            n = pub.get_subscription_count() - (topic in heard_topics)
            if matched.get(topic) != n:
                matched[topic] = n
                print(f"stranger: forged to {n} other subscribers of {topic}",
                      file=sys.stderr, flush=True)

    def forge_and_report() -> None:
        forge()
        report_matches()

    def replay() -> None:
        for topic, data in list(heard):
            pubs[topic].publish(String(data=data))  # not in ``mine``: it is someone else's
            sent["replayed"] += 1

    node.create_timer(0.2, forge_and_report)
    node.create_timer(1.0, replay)
    running = _until(seconds)
    while running():
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps(sent), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
