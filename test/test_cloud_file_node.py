"""cloud_file_node publishes a PLY / PCD / NPY file as a PointCloud2, moved by its static transform.

The node runs as its own process (as `ros2 run` starts it) in a namespace of
its own; the files are written here with open3d.
"""
from __future__ import annotations

import os
import random
import sys
import time

import numpy as np
import open3d as o3d
import pytest
import rclpy
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2

from demos_ros.ros import qos
from demos_ros.ros.cloud_file_node import CloudFileError, SceneCloud, read_cloud_file, transform_cloud
from demos_ros.ros.pointcloud2 import read_points, unpack_rgb

import ros_processes

NS = f"/cloud_file_test_{os.getpid()}_{random.randrange(1 << 30)}"
MODULE = "demos_ros.ros.cloud_file_node"


def scene(n: int = 400, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    xyz = rng.uniform(-4.0, 4.0, size=(n, 3))                     # (N, 3)
    rgb = rng.integers(0, 256, size=(n, 3), dtype=np.uint8)        # (N, 3)
    return xyz, rgb


def write_o3d(path, xyz, rgb=None) -> None:
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(xyz))
    if rgb is not None:
        pcd.colors = o3d.utility.Vector3dVector(rgb / 255.0)
    assert o3d.io.write_point_cloud(str(path), pcd)


def receive(*ros_args: str, count: int = 2, profile=None, timeout: float = 30.0) -> tuple[list, int | None, str]:
    """Start the node with ``ros_args``; the clouds a subscriber (best effort unless ``profile``) received,
    the node's exit code and its log."""
    proc = ros_processes.start([sys.executable, "-m", MODULE, "--ros-args", "-r", f"__ns:={NS}", *ros_args])
    got: list = []
    try:
        with rclpy.init():
            node = Node("cloud_file_observer", namespace=NS)
            node.create_subscription(PointCloud2, "cloud", got.append, profile or qos.sensor_data())
            deadline = time.monotonic() + timeout
            while time.monotonic() < deadline and len(got) < count and proc.poll() is None:
                rclpy.spin_once(node, timeout_sec=0.1)
            node.destroy_node()
    finally:
        code = proc.stop()
    return got, code, proc.log()


def test_ply_with_colours_is_published_moved_by_the_static_transform(tmp_path):
    xyz, rgb = scene()
    write_o3d(tmp_path / "room.ply", xyz, rgb)
    # camera frame (x right, y down, z forward) 1.2 m above the floor -> map (x forward, z up)
    q = [-0.5, 0.5, -0.5, 0.5]
    got, code, log = receive("-p", f"file:={tmp_path / 'room.ply'}", "-p", "frame_id:=map", "-p", "rate_hz:=5.0",
                             "-p", "translation:=[1.0, 2.0, 1.2]", "-p", f"rotation:={q}")
    assert len(got) >= 2 and code == 0, log
    R = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # camera z -> map x, camera x -> map -y
    expected = xyz @ R.T + [1.0, 2.0, 1.2]
    for msg in got:
        assert msg.header.frame_id == "map"
        pts = read_points(msg, fields=("rgb",))
        np.testing.assert_allclose(pts.xyz(), expected, atol=1e-4)
        np.testing.assert_array_equal(unpack_rgb(pts.fields["rgb"]), rgb)
    stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in got]
    assert stamps[-1] > stamps[0]                                  # re-sent with fresh stamps


def test_pcd_published_once_reaches_a_transient_local_subscriber(tmp_path):
    xyz, _ = scene(250, seed=8)
    write_o3d(tmp_path / "scan.pcd", xyz)
    got, code, log = receive("-p", f"file:={tmp_path / 'scan.pcd'}", "-p", "rate_hz:=0.0", "-p", "frame_id:=lidar",
                             count=1, profile=qos.latched())
    assert len(got) == 1 and code == 0, log
    assert got[0].header.frame_id == "lidar" and [f.name for f in got[0].fields] == ["x", "y", "z"]
    np.testing.assert_allclose(read_points(got[0]).xyz(), xyz, atol=1e-5)


def test_missing_file_is_a_clear_error_and_exit_status_2(tmp_path):
    missing = tmp_path / "nowhere.ply"
    proc = ros_processes.start([sys.executable, "-m", MODULE, "--ros-args", "-r", f"__ns:={NS}",
                                "-p", f"file:={missing}"])
    code = proc.proc.wait(timeout=60)
    assert code == 2, proc.log()
    assert f"'{missing}': no such file" in proc.log() and "Traceback" not in proc.log()


def test_npy_points_are_read_and_non_finite_ones_dropped(tmp_path):
    xyz, _ = scene(10)
    xyz[3] = np.nan
    np.save(tmp_path / "pts.npy", xyz)
    cloud = read_cloud_file(tmp_path / "pts.npy")
    np.testing.assert_allclose(cloud.xyz, np.delete(xyz, 3, axis=0), atol=1e-6)
    assert cloud.rgb is None and cloud.xyz.dtype == np.float32


@pytest.mark.parametrize("name, content, problem", [
    ("bad.npy", np.zeros((5, 4)), "expected a numeric (N, 3) array"),
    ("bad.ply", b"this is not a ply file\n", "open3d read no points"),
    ("bad.xyzrgb", b"", "unknown kind of cloud file"),
    ("nan.npy", np.full((3, 3), np.inf), "holds no finite point"),
])
def test_unreadable_files_name_the_file_and_the_problem(tmp_path, name, content, problem):
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        np.save(path, content)
    with pytest.raises(CloudFileError, match="'.*" + name.replace(".", r"\.") + "'") as err:
        read_cloud_file(path)
    assert problem in str(err.value)


def test_bad_transform_is_refused():
    cloud = SceneCloud(np.zeros((2, 3), np.float32), None)
    with pytest.raises(CloudFileError, match="rotation"):
        transform_cloud(cloud, [0, 0, 0], [0, 0, 0, 0])
    with pytest.raises(CloudFileError, match="translation"):
        transform_cloud(cloud, [0, np.nan, 0], [0, 0, 0, 1])
