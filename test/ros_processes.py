"""Starting and stopping ROS node processes in tests, as `ros2 run` / launch would.

Each process gets the test's full environment (loopback discovery and the
session's domain id from conftest.py), its own process group (so a signal
reaches it and nothing else), and a log file instead of a pipe (a chatty node
can never block on a full pipe).
"""
from __future__ import annotations

import os
import signal
import subprocess
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor


@dataclass
class NodeProcess:
    proc: subprocess.Popen
    log_path: Path

    @property
    def pid(self) -> int:
        return self.proc.pid

    def poll(self):
        return self.proc.poll()

    def log(self, tail: int = 3000) -> str:
        return self.log_path.read_text(errors="replace")[-tail:]

    def stop(self, sig: int = signal.SIGINT, timeout: float = 15.0) -> int | None:
        """Signal the process group; SIGKILL it after ``timeout``. Returns the exit code,
        or None when it had to be killed."""
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, sig)
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(timeout=5)
            return None


def start(args: list[str], log_path: Path | None = None, **popen) -> NodeProcess:
    """Start ``args`` in a new session with the test environment, output to ``log_path``."""
    if log_path is None:
        fd, name = tempfile.mkstemp(prefix="demos_ros_node_", suffix=".log")
        os.close(fd)
        log_path = Path(name)
    with open(log_path, "w") as log:
        proc = subprocess.Popen(args, env=popen.pop("env", dict(os.environ)), stdout=log,
                                stderr=subprocess.STDOUT, start_new_session=True, **popen)
    return NodeProcess(proc, Path(log_path))


@contextmanager
def context_node(name: str, namespace: str):
    """A test-side rclpy node on a context of its own, with a single-threaded executor bound to
    that context as ``node.executor_for_test``; everything is shut down on exit."""
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node(name, namespace=namespace, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    node.executor_for_test = executor
    try:
        yield node
    finally:
        executor.shutdown(timeout_sec=5.0)
        node.destroy_node()
        rclpy.shutdown(context=context)
