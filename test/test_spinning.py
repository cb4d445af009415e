"""A signal that shuts the context down while a node is being built is a clean shutdown."""
from __future__ import annotations

import pytest
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from std_msgs.msg import String

from demos_ros.ros.spinning import construct


def test_shutdown_during_construction_is_reported_as_shutdown():
    def slow_node():
        node = Node("construct_probe")
        rclpy.shutdown()                         # what the SIGINT handler does mid-constructor
        node.create_publisher(String, "out", 1)  # rclpy: "rcl node's context is invalid"
        return node

    rclpy.init()
    with pytest.raises(ExternalShutdownException):
        construct(slow_node)


def test_other_construction_errors_still_raise():
    def broken_node():
        raise ValueError("bad parameter")

    with pytest.raises(ValueError):
        construct(broken_node)
