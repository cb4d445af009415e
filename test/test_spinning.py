"""What a node's process does when its construction fails or is interrupted (``spinning.run``).

Each case runs a small node program in a process of its own, as `ros2 run`
would, and checks what a user sees: the exit status and the log.
"""
from __future__ import annotations

import signal
import sys
import time

import pytest
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from std_msgs.msg import String

from demos_ros.ros.spinning import construct

import ros_processes

# argv[1] picks how make_node() behaves; 'ready' / 'building' lines tell the test where it is.
NODE_PROGRAM = '''
import sys, time
import rclpy
from rclpy.node import Node
from std_msgs.msg import String
from demos_ros.ros.spinning import run

MODE = sys.argv[1]

def make_node():
    if MODE == "unexpected":
        raise ZeroDivisionError("a defect in the node's constructor")
    if MODE == "reported":
        raise LookupError("no preset called 'bogus'")
    if MODE == "build_then_node":      # a long build before the node exists (a scenario, a scan)
        print("building", flush=True)
        time.sleep(2.0)
        return Node("spinning_probe")
    if MODE == "node_then_build":      # the node exists, its publishers come after a long build
        node = Node("spinning_probe")
        print("building", flush=True)
        time.sleep(2.0)
        node.create_publisher(String, "out", 1)
        return node
    class Probe(Node):
        def destroy_node(self):
            print("destroyed", flush=True)      # the node's own clean-up (a child process, a file) runs
            super().destroy_node()
    node = Probe("spinning_probe")
    node.create_timer(0.01, lambda: None)
    print("ready", flush=True)
    return node

def on_error(exc):
    if isinstance(exc, LookupError):
        rclpy.logging.get_logger("spinning_probe").fatal(f"cannot build: {exc}")
        return 3
    return None

run(make_node, on_error=on_error)
print("main returned", flush=True)
'''


def start(mode: str) -> ros_processes.NodeProcess:
    return ros_processes.start([sys.executable, "-c", NODE_PROGRAM, mode])


def wait_for(proc: ros_processes.NodeProcess, line: str, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while line not in proc.log() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert line in proc.log(), f"no '{line}' from the node:\n{proc.log()}"


def test_unexpected_construction_error_exits_nonzero_with_its_traceback():
    proc = start("unexpected")
    code = proc.proc.wait(timeout=30)
    log = proc.log()
    assert code == 1, log
    assert "Traceback" in log and "ZeroDivisionError: a defect in the node's constructor" in log, log
    assert "main returned" not in log


def test_error_the_hook_reports_exits_with_its_status_and_no_traceback():
    proc = start("reported")
    code = proc.proc.wait(timeout=30)
    log = proc.log()
    assert code == 3, log
    assert "cannot build: no preset called 'bogus'" in log, log
    assert "Traceback" not in log


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("mode", ["build_then_node", "node_then_build"])
def test_signal_during_construction_exits_0(mode, sig):
    """SIGINT interrupts the build (KeyboardInterrupt); SIGTERM (launch's escalation, `docker stop`)
    only shuts the context down, and the build's next rclpy call fails: both are a clean exit."""
    proc = start(mode)
    try:
        wait_for(proc, "building")
    finally:
        code = proc.stop(sig, timeout=30)
    log = proc.log()
    assert code == 0, log
    assert "Traceback" not in log and "main returned" in log, log


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_while_spinning_exits_0(sig):
    proc = start("spin")
    try:
        wait_for(proc, "ready")
    finally:
        code = proc.stop(sig, timeout=30)
    assert code == 0 and "Traceback" not in proc.log(), proc.log()
    assert "destroyed" in proc.log() and "main returned" in proc.log(), proc.log()


def test_shutdown_during_construction_is_reported_as_shutdown():
    def slow_node():
        node = Node("construct_probe")
        rclpy.shutdown()                         # what the SIGINT handler does mid-constructor
        node.create_publisher(String, "out", 1)  # rclpy: "rcl node's context is invalid"
        return node

    rclpy.init()
    with pytest.raises(ExternalShutdownException):
        construct(slow_node)
