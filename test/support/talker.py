"""Publisher process of the graph test: every message type on its own topic every 15 ms.

Waits until every publisher is matched (no sleeps), then publishes ``ticks`` samples per topic
from a 15 ms timer, stamping each header with the node clock, and exits.
"""

import sys

import movingmass_interfaces.msg as mmsg
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sample_messages import MESSAGE_TYPES, sample

PERIOD_S = 0.015


class Talker(Node):
    def __init__(self) -> None:
        super().__init__('graph_test_talker')
        self.ticks = self.declare_parameter('ticks', 200).value
        qos = QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE)
        self.pubs = {t: self.create_publisher(getattr(mmsg, t), f'/graph_test/{t}', qos) for t in MESSAGE_TYPES}
        self.k = 0
        self.timer = None
        self.done = False
        self.wait_timer = self.create_timer(0.01, self.start_when_matched)

    def start_when_matched(self) -> None:
        if all(p.get_subscription_count() >= 1 for p in self.pubs.values()):
            self.wait_timer.cancel()
            self.timer = self.create_timer(PERIOD_S, self.publish_all)

    def publish_all(self) -> None:
        stamp = self.get_clock().now().to_msg()
        for type_name, pub in self.pubs.items():
            msg = sample(type_name, self.k)
            msg.header.stamp = stamp
            pub.publish(msg)
        self.k += 1
        if self.k >= self.ticks:
            self.timer.cancel()
            self.done = True


def main() -> int:
    rclpy.init(args=sys.argv)
    node = Talker()
    try:
        while rclpy.ok() and not node.done:
            rclpy.spin_once(node, timeout_sec=0.1)
        # Reliable delivery: stay until the subscriber confirms it has everything (it exits first).
        while rclpy.ok() and any(p.get_subscription_count() > 0 for p in node.pubs.values()):
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
