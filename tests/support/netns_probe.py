"""A publisher or a subscriber of one best-effort topic, for the network namespace tests:
``netns_probe.py pub SECONDS`` publishes a counter at 50 Hz; ``netns_probe.py sub
SECONDS`` prints, per message received, the machine's monotonic time (the same clock in
every namespace) and the counter.  Discovery and transports come from the environment."""

from __future__ import annotations

import sys
import time


def main() -> int:
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    role, seconds = sys.argv[1], float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node(f"netns_probe_{role}")
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    if role == "pub":
        pub = node.create_publisher(String, "/netns_probe", qos)
        count = [0]

        def tick() -> None:
            count[0] += 1
            pub.publish(String(data=str(count[0])))

        node.create_timer(0.02, tick)
    else:
        node.create_subscription(
            String, "/netns_probe", lambda m: print(f"{time.monotonic():.3f} {m.data}", flush=True), qos)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
