"""Test peer: publishes a seeded sequence of BodyFrame messages on `body_frames`.

Run as a separate process by test_body_frame_two_process.py; it publishes
frames 0, 1, 2, ... (looping over the seeded sequence) at 30 Hz until SIGINT.
"""
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from builtin_interfaces.msg import Time

sys.path.insert(0, __file__.rsplit("/", 1)[0] + "/..")
from test_body_messages import random_frames  # noqa: E402

from demos_ros.msg import BodyFrame  # noqa: E402
from demos_ros.ros.body_msgs import frames_to_msgs  # noqa: E402

SEED, T = 11, 30


class Talker(Node):
    def __init__(self):
        super().__init__("body_frame_talker")
        qos = QoSProfile(depth=T, reliability=ReliabilityPolicy.RELIABLE)
        self.pub = self.create_publisher(BodyFrame, "body_frames", qos)
        self.msgs = frames_to_msgs(random_frames(T, seed=SEED), Time(sec=42), "map", "talker")
        self.i = 0
        self.create_timer(1.0 / 30.0, self.tick)

    def tick(self):
        self.pub.publish(self.msgs[self.i % T])
        self.i += 1


def main():
    try:
        with rclpy.init():
            rclpy.spin(Talker())
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


if __name__ == "__main__":
    main()
