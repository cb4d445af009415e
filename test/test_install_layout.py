"""`make setup` installs demos_ros where ROS tools look for it (ament index, share/, lib/)."""
import os
import sys
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.node import Node
from ament_index_python.packages import get_package_prefix, get_package_share_directory

import ros_processes

REPO = Path(__file__).resolve().parents[1]
PREFIX = Path(sys.prefix)


def test_ament_index_finds_package_in_the_venv():
    assert Path(get_package_prefix("demos_ros")) == PREFIX
    share = Path(get_package_share_directory("demos_ros"))
    assert (PREFIX / "share/ament_index/resource_index/packages/demos_ros").is_file()
    assert (share / "package.xml").read_text() == (REPO / "package.xml").read_text()
    for sub in ("launch", "config", "msg"):
        assert (share / sub).is_dir(), sub
    shipped = [p for p in (REPO / "config").rglob("*") if p.is_file()]
    assert REPO / "config" / "ros" / "fastdds_shm.xml" in shipped
    for path in shipped:  # every config file, the transport profile included, as in the checkout
        installed = share / path.relative_to(REPO)
        assert installed.is_file() and installed.read_bytes() == path.read_bytes(), \
            f"{installed} is missing or stale (run `make setup`)"


def test_interfaces_are_registered():
    index = PREFIX / "share/ament_index/resource_index/rosidl_interfaces/demos_ros"
    assert set(index.read_text().split()) >= {"msg/BodyFrame.msg", "msg/Motion.msg", "msg/BodyFrame.idl"}


def test_every_node_of_the_cmake_build_is_installed():
    """Each executable CMakeLists.txt registers (DEMOS_NODES) has its shim under lib/demos_ros."""
    cmake = (Path(__file__).resolve().parents[1] / "CMakeLists.txt").read_text()
    block = cmake.split("set(DEMOS_NODES", 1)[1].split(")", 1)[0]
    names = [entry.strip().strip('"').split("=")[0] for entry in block.split() if "=" in entry]
    assert {"perception_node", "scenario_node", "synthesis_node", "cloud_file_node", "bag_player"} <= set(names)
    for name in names:
        shim = PREFIX / "lib" / "demos_ros" / name
        assert shim.is_file() and os.access(shim, os.X_OK), f"{shim} is missing (run `make setup`)"


@pytest.mark.parametrize("executable, node_name", [("perception_node", "perception_node"),
                                                   ("scenario_node", "scenario_node"),
                                                   ("synthesis_node", "synthesis_node")])
def test_node_executable_starts_the_node_without_an_activated_venv(executable, node_name):
    """What `ros2 run demos_ros <executable>` and launch_ros start: lib/demos_ros/<executable>."""
    shim = PREFIX / "lib" / "demos_ros" / executable
    assert shim.is_file() and os.access(shim, os.X_OK)
    env = {k: v for k, v in os.environ.items() if k != "VIRTUAL_ENV"}
    env["PATH"] = "/usr/bin:/bin"  # the shim must find the venv's python by itself
    proc = ros_processes.start([str(shim), "--ros-args", "-r", f"__node:={node_name}_probe"], env=env, cwd="/")
    try:
        with rclpy.init():
            observer = Node("install_layout_observer")
            deadline = time.monotonic() + 30.0
            seen = False
            while not seen and time.monotonic() < deadline and proc.poll() is None:
                rclpy.spin_once(observer, timeout_sec=0.2)
                seen = f"{node_name}_probe" in observer.get_node_names()
            observer.destroy_node()
    finally:
        code = proc.stop()
    assert seen, f"{executable} never joined the ROS graph; output:\n{proc.log()}"
    assert code == 0, f"exit code {code} after SIGINT:\n{proc.log()}"
