"""Running a node until SIGINT/SIGTERM, shared by every demos_ros executable.

Every node's ``main()`` is ``run(make_node, args)``; a node whose construction
can fail on bad input passes an ``on_error`` hook that turns those errors into
a log line and an exit status instead of a traceback.
"""
from __future__ import annotations

from typing import Callable, Optional, Sequence

import rclpy
from rclpy._rclpy_pybind11 import InvalidHandle, RCLError
from rclpy.exceptions import NotInitializedException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

# Called with an exception raised while the node is being built; returns the
# process exit status for an error it has reported, or None to let it propagate
# (a traceback and exit status 1).
ErrorHook = Callable[[Exception], Optional[int]]


def fatal_on(node_name: str, rules: Sequence[tuple[type | tuple[type, ...], str]]) -> ErrorHook:
    """An ``on_error`` hook: the first rule whose exception type(s) match logs its message
    (``{exc}`` replaced by the error) as one fatal line of ``node_name`` and exits with status 2;
    any other exception propagates."""
    def hook(exc: Exception) -> Optional[int]:
        for types, message in rules:
            if isinstance(exc, types):
                rclpy.logging.get_logger(node_name).fatal(message.replace("{exc}", str(exc)))
                return 2
        return None
    return hook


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


def destroy(node: Node) -> None:
    """``node.destroy_node()``, also after a signal has shut the context down (rclpy then may
    refuse to destroy handles of the dead context: that error is the shutdown, not a defect)."""
    try:
        node.destroy_node()
    except (RCLError, RuntimeError):
        if node.context.ok():
            raise


def construct(make_node: Callable[[], Node]) -> Node:
    """``make_node()``, turning a signal that arrives while the node is being built into shutdown.

    rclpy's signal handler shuts the context down without interrupting Python
    code, so the work that was under way (building a scenario) finishes and
    the next rclpy call fails: RCLError "rcl node's context is invalid" between
    creating a node's handle and its publishers, InvalidHandle when the
    shutdown already destroyed the node, NotInitializedException when the
    node is created after the signal.  Each is reported as the
    ExternalShutdownException it is, unless the context is still valid.
    """
    try:
        return make_node()
    except (RCLError, InvalidHandle, NotInitializedException) as exc:
        if rclpy.ok():
            raise
        raise ExternalShutdownException() from exc


def run(make_node: Callable[[], Node], args=None, *, on_error: ErrorHook | None = None) -> None:
    """The body of every node's ``main()``: init, build, spin, exit cleanly on a signal.

    A signal during construction or spinning exits with status 0, and a node that was built is
    destroyed on the way out (:func:`destroy`: its own clean-up, e.g. a child process, runs).  Any other
    exception from ``make_node()`` goes to ``on_error`` first: when it returns
    an exit status the process exits with it (``SystemExit``); when it returns
    None, or there is no hook, the exception propagates.
    """
    try:
        with rclpy.init(args=args):
            try:
                node = construct(make_node)
            except (KeyboardInterrupt, ExternalShutdownException):
                raise
            except Exception as exc:
                status = on_error(exc) if on_error is not None else None
                if status is None:
                    raise
                raise SystemExit(status) from exc
            try:
                spin(node)
            finally:
                destroy(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
