"""Running a node until SIGINT/SIGTERM, shared by every demos_ros executable."""
from __future__ import annotations

from typing import Callable

import rclpy
from rclpy._rclpy_pybind11 import InvalidHandle, RCLError
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


def spin(node: Node) -> None:
    """``rclpy.spin``, treating rclpy's known shutdown races as the shutdown they are.

    A SIGINT/SIGTERM can shut the context down while the executor is building
    its wait set or taking a message; rclpy then raises RCLError "the given
    context is not valid" (ros2/rclpy#1166) or, from ``take_message``, a
    pybind11 RuntimeError "Unable to convert call argument", instead of
    ExternalShutdownException. Such an error is re-raised unless the context
    has indeed been shut down.
    """
    try:
        rclpy.spin(node)
    except (RCLError, RuntimeError):
        if node.context.ok():
            raise


def construct(make_node: Callable[[], Node]) -> Node:
    """``make_node()``, turning a signal that arrives while the node is being built into shutdown.

    A node that does real work in its constructor (building a scenario) can
    be interrupted between creating its handle and its publishers; rclpy then
    raises RCLError "rcl node's context is invalid" (or InvalidHandle, when the
    shutdown already destroyed the node).  That is reported as the
    ExternalShutdownException it is, unless the context is still valid.
    """
    try:
        return make_node()
    except (RCLError, InvalidHandle) as exc:
        if rclpy.ok():
            raise
        raise ExternalShutdownException() from exc


def run(make_node: Callable[[], Node], args=None) -> None:
    """The body of every node's ``main()``: init, build, spin, exit cleanly on a signal."""
    try:
        with rclpy.init(args=args):
            spin(construct(make_node))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
