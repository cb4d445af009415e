"""The perception node in its own process: published maps equal the core's output.

The test process publishes a known cloud and body pose over DDS (loopback,
own domain id from conftest), receives the node's OccupancyGrid and the two
PointCloud2 maps, decodes them and compares them with
``demos_ros.core.perception.perceive`` run here on the same cloud and pose.
It also feeds bad input (truncated cloud, NaN pose) and checks the node keeps
publishing, and that SIGINT/SIGTERM stop it with exit code 0.
"""
from __future__ import annotations

import math
import os
import random
import signal
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid
from rcl_interfaces.msg import ParameterType
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from demos_ros.core.perception.cloud import SceneCloud
from demos_ros.core.perception.config import PerceptionConfig
from demos_ros.core.perception.pblsp import perceive
from demos_ros.ros.perception_node import colour_ramp, elevation_to_occupancy, yaw_from_quaternion
from demos_ros.ros.pointcloud2 import create_cloud, read_points

import ros_processes

REPO = Path(__file__).resolve().parents[1]
ELEV_LO, ELEV_HI = -1.2, 0.8  # node defaults (config/ros/perception_node.yaml)
BOX = (1.0, 1.6, -0.3, 0.3, 0.5)  # x0, x1, y0, y1, height of a box on the floor
STARTUP_S = 30.0  # generous: the machine is shared
# Everything runs in a namespace of its own, so that other ROS processes on the same
# domain id cannot feed this test (the node's topic names are relative).
NS = f"/perception_test_{os.getpid()}_{random.randrange(1 << 30)}"


# ---------------------------------------------------------------- scene and helpers


def scene_points() -> np.ndarray:
    """Floor (z = 0) over 8 x 8 m, a 0.5 m box ahead of the root, a wall, a few NaN points."""
    g = np.arange(-4.0, 4.0, 0.05)
    fx, fy = np.meshgrid(g, g, indexing="ij")
    floor = np.stack([fx.ravel(), fy.ravel(), np.zeros(fx.size)], axis=1)  # (N, 3)
    floor = floor[~((floor[:, 0] >= BOX[0]) & (floor[:, 0] <= BOX[1])
                    & (floor[:, 1] >= BOX[2]) & (floor[:, 1] <= BOX[3]))]
    t = np.arange(0.0, 1.0001, 0.05)
    bx, by = np.meshgrid(BOX[0] + t * (BOX[1] - BOX[0]), BOX[2] + t * (BOX[3] - BOX[2]), indexing="ij")
    top = np.stack([bx.ravel(), by.ravel(), np.full(bx.size, BOX[4])], axis=1)
    wy, wz = np.meshgrid(np.arange(-2.0, 2.0, 0.05), np.arange(0.0, 2.5, 0.05), indexing="ij")
    wall = np.stack([np.full(wy.size, -1.5), wy.ravel(), wz.ravel()], axis=1)
    pts = np.concatenate([floor, top, wall]).astype(np.float32)
    pts[::997] = np.nan
    return pts


def pose_message(root, yaw, frame="map") -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in root)
    msg.pose.orientation.z, msg.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return msg


def start_node(log_path: Path, *ros_args: str) -> ros_processes.NodeProcess:
    return ros_processes.start(
        [sys.executable, "-m", "demos_ros.ros.perception_node", "--ros-args", "-r", f"__ns:={NS}", *ros_args],
        log_path, cwd=REPO)


def stop_node(proc: ros_processes.NodeProcess, sig: int = signal.SIGINT, timeout: float = 15.0) -> int:
    """Signal the node's process group; fail when it does not exit in time."""
    code = proc.stop(sig, timeout)
    if code is None:
        pytest.fail(f"node did not exit within {timeout} s of signal {sig}")
    return code


def spin_until(node, condition, timeout: float, what: str, log_path: Path, tick=None) -> None:
    """Spin ``node`` until ``condition()``; call ``tick()`` every 0.2 s meanwhile."""
    deadline = time.monotonic() + timeout
    next_tick = 0.0
    while not condition():
        now = time.monotonic()
        if now > deadline:
            pytest.fail(f"timed out after {timeout} s waiting for {what}; node log:\n{log_path.read_text()}")
        if tick is not None and now >= next_tick:
            tick()
            next_tick = now + 0.2
        spin_once(node, timeout_sec=0.05)


@pytest.fixture
def client():
    """A node on a context of its own, with an executor bound to that context."""
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("perception_test_client", namespace=NS, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    node.executor_for_test = executor
    yield node
    executor.shutdown(timeout_sec=5.0)
    node.destroy_node()
    rclpy.shutdown(context=context)


def spin_once(node, timeout_sec: float) -> None:
    node.executor_for_test.spin_once(timeout_sec=timeout_sec)


def spin_future(node, future, timeout_sec: float) -> None:
    node.executor_for_test.spin_until_future_complete(future, timeout_sec=timeout_sec)


class Outputs:
    """Latest message and count per output topic."""

    def __init__(self, node) -> None:
        self.latest: dict[str, object] = {}
        self.count = {"grid": 0, "bev": 0, "sap": 0}
        reliable = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE)
        for key, mtype, topic in (("grid", OccupancyGrid, "perception/bev_elevation"),
                                  ("bev", PointCloud2, "perception/bev_points"),
                                  ("sap", PointCloud2, "perception/sap_points")):
            node.create_subscription(mtype, topic, self._store(key), reliable)

    def _store(self, key):
        def callback(msg):
            self.latest[key] = msg
            self.count[key] += 1
        return callback

    def all_after(self, counts: dict[str, int]) -> bool:
        return all(self.count[k] > counts.get(k, 0) for k in self.count)


# ---------------------------------------------------------------- decoding and checks


def decode_grid(grid: OccupancyGrid):
    """Cell values (M, M) indexed [a = grid x, b = grid y] and world centres (M, M, 2)."""
    M = grid.info.width
    values = np.asarray(grid.data, dtype=np.int16).reshape(grid.info.height, M).T  # (M, M) [a, b]
    res = grid.info.resolution
    o = grid.info.origin
    psi = 2.0 * math.atan2(o.orientation.z, o.orientation.w)
    t = (np.arange(M) + 0.5) * res  # (M,) cell centre in the grid frame
    gx, gy = np.meshgrid(t, t, indexing="ij")  # (M, M) [a, b]
    wx = o.position.x + math.cos(psi) * gx - math.sin(psi) * gy
    wy = o.position.y + math.sin(psi) * gx + math.cos(psi) * gy
    return values, np.stack([wx, wy], axis=-1), psi


def check_against_core(out: Outputs, scene: SceneCloud, root, yaw, cfg: PerceptionConfig) -> None:
    p = perceive(scene, root, yaw, cfg)
    grid: OccupancyGrid = out.latest["grid"]
    M, cell = cfg.M, cfg.S / cfg.M

    # --- OccupancyGrid: geometry, values, and where the box shows up
    assert (grid.info.width, grid.info.height) == (M, M)
    assert grid.info.resolution == pytest.approx(cell, rel=1e-6)
    assert grid.header.frame_id == "map"
    values, centres, psi = decode_grid(grid)
    assert math.isclose(math.remainder(psi - yaw, 2 * math.pi), 0.0, abs_tol=1e-6)
    np.testing.assert_allclose(centres[M // 2, M // 2], root[:2], atol=1e-6)  # odd M: root in centre bin
    np.testing.assert_array_equal(values < 0, ~p.bep_mask)
    decoded = ELEV_LO + values * ((ELEV_HI - ELEV_LO) / 100.0)  # elevation B of each non-empty bin
    np.testing.assert_allclose(decoded[p.bep_mask], p.bep[p.bep_mask], atol=0.5 * (ELEV_HI - ELEV_LO) / 100 + 1e-6)
    np.testing.assert_array_equal(values.T.ravel(), elevation_to_occupancy(p.bep, p.bep_mask, ELEV_LO, ELEV_HI))
    box_top = cfg.C0 - (root[2] + cfg.bev_camera_offset - BOX[4])  # elevation of the box's top
    high = np.abs(decoded - box_top) < 0.03  # bins whose highest surface is the box top
    margin = cell * math.sqrt(2) / 2 + 1e-6
    cx, cy = centres[high & p.bep_mask].T
    assert cx.size >= 4
    assert np.all((cx > BOX[0] - margin) & (cx < BOX[1] + margin) & (cy > BOX[2] - margin) & (cy < BOX[3] + margin))

    # --- bev_points: one point per non-empty bin at its surface height
    bev = read_points(out.latest["bev"], ["rgb"])
    assert len(bev) == int(p.bep_mask.sum())
    surface = root[2] + cfg.bev_camera_offset - (cfg.C0 - p.bep[p.bep_mask])  # (n,) world z
    np.testing.assert_allclose(bev.x, centres[..., 0][p.bep_mask], atol=1e-5)
    np.testing.assert_allclose(bev.y, centres[..., 1][p.bep_mask], atol=1e-5)
    np.testing.assert_allclose(bev.z, surface, atol=1e-5)
    on_box = np.abs(bev.z - BOX[4]) < 0.02
    assert on_box.sum() >= 4 and np.all(bev.x[on_box] > BOX[0] - margin) and np.all(bev.x[on_box] < BOX[1] + margin)

    # --- sap_points: bin directions at the bins' angular depth
    sap = read_points(out.latest["sap"], ["rgb"])
    assert len(sap) == int(p.sap_mask.sum()) > 0
    off = sap.xyz().astype(np.float64) - root  # (n, 3)
    depth = np.linalg.norm(off, axis=1)
    np.testing.assert_allclose(depth, p.sap[p.sap_mask], rtol=1e-5, atol=1e-5)
    L1, L2 = cfg.L1, cfg.L2
    i, j = np.nonzero(p.sap_mask)  # (n,) longitude, latitude bins
    lon = -math.pi + (i + 0.5) * (2 * math.pi / L1) + yaw  # world azimuth of the bin centre
    lat = -math.pi / 2 + (j + 0.5) * (math.pi / L2)
    want = np.stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)], axis=1)
    np.testing.assert_allclose(off / depth[:, None], want, atol=1e-4)


# ---------------------------------------------------------------- the tests


def test_published_maps_equal_core_output_and_survive_bad_input(client, tmp_path):
    log_path = tmp_path / "node.log"
    cfg = PerceptionConfig.from_config()
    pts = scene_points()
    header = Header(frame_id="map")
    cloud_msg = create_cloud(header, pts)
    scene = SceneCloud.from_points(pts[np.isfinite(pts).all(axis=1)], cfg)
    root1, yaw1 = np.array([0.3, -0.2, 0.95]), 0.4
    root2, yaw2 = np.array([-0.5, 1.0, 0.9]), -2.0

    out = Outputs(client)
    reliable = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
    cloud_pub = client.create_publisher(PointCloud2, "cloud", reliable)
    pose_pub = client.create_publisher(PoseStamped, "body_pose", reliable)
    proc = start_node(log_path, "-p", "rate_hz:=20.0")
    try:
        def send(cloud, pose):
            def tick():
                cloud_pub.publish(cloud)
                pose_pub.publish(pose)
            return tick

        spin_until(client, lambda: out.all_after({}), STARTUP_S, "the first maps", log_path,
                   tick=send(cloud_msg, pose_message(root1, yaw1)))
        check_against_core(out, scene, root1, yaw1, cfg)

        # Bad input: truncated cloud and NaN pose are dropped, publishing goes on.
        bad_cloud = create_cloud(header, pts[:100])
        bad_cloud.data = bad_cloud.data[:-7]
        nan_pose = pose_message(root1, yaw1)
        nan_pose.pose.position.x = float("nan")
        before = dict(out.count)
        spin_until(client, lambda: all(out.count[k] >= before[k] + 10 for k in before), 15.0,
                   "maps after bad input", log_path, tick=send(bad_cloud, nan_pose))
        assert proc.poll() is None, "node died on bad input"
        check_against_core(out, scene, root1, yaw1, cfg)  # previous scene and pose kept

        # A new pose moves the maps.
        def at_root2() -> bool:
            grid = out.latest["grid"]
            return abs(2.0 * math.atan2(grid.info.origin.orientation.z, grid.info.origin.orientation.w)
                       - yaw2) < 1e-3 and "bev" in out.latest
        spin_until(client, at_root2, 15.0, "maps for the second pose", log_path,
                   tick=send(cloud_msg, pose_message(root2, yaw2)))
        seen = dict(out.count)
        spin_until(client, lambda: out.all_after(seen), 15.0, "one more set of maps", log_path)
        check_against_core(out, scene, root2, yaw2, cfg)
    finally:
        rc = stop_node(proc, signal.SIGINT)
    log = log_path.read_text()
    assert rc == 0, f"exit code {rc} after SIGINT; log:\n{log}"
    assert "dropped a malformed cloud" in log and "'data'" in log, log
    assert "ignored a body pose" in log, log


def test_waits_for_input_validates_parameters_and_stops_on_sigterm(client, tmp_path):
    log_path = tmp_path / "node.log"
    proc = start_node(log_path, "-r", "__node:=perception_probe",
                      "--params-file", str(REPO / "config" / "ros" / "perception_node.yaml"),
                      "-p", "rate_hz:=50.0")
    try:
        params = AsyncParameterClient(client, f"{NS}/perception_probe")
        assert params.wait_for_services(timeout_sec=STARTUP_S), log_path.read_text()

        def set_params(*items):
            future = params.set_parameters([Parameter(name, value=value) for name, value in items])
            spin_future(client, future, timeout_sec=10.0)
            assert future.done(), "set_parameters timed out"
            return future.result().results

        (bad_order,) = set_params(("elevation_min", 1.0))  # above elevation_max 0.8
        assert not bad_order.successful and "elevation_max" in bad_order.reason
        (too_fast,) = set_params(("rate_hz", 1000.0))  # outside the declared range
        assert not too_fast.successful
        (ok,) = set_params(("rate_hz", 10.0))
        assert ok.successful
        future = params.get_parameters(["rate_hz", "elevation_min"])
        spin_future(client, future, timeout_sec=10.0)
        values = future.result().values
        assert values[0].type == ParameterType.PARAMETER_DOUBLE and values[0].double_value == 10.0
        assert values[1].double_value == ELEV_LO

        deadline = time.monotonic() + 10.0
        while "waiting for a PointCloud2" not in log_path.read_text() and time.monotonic() < deadline:
            spin_once(client, timeout_sec=0.1)
    finally:
        rc = stop_node(proc, signal.SIGTERM)
    log = log_path.read_text()
    assert f"waiting for a PointCloud2 on '{NS}/cloud' and a PoseStamped on '{NS}/body_pose'" in log, log
    assert rc == 0, f"exit code {rc} after SIGTERM; log:\n{log}"


# ---------------------------------------------------------------- pure encodings


def test_elevation_to_occupancy_scale_empty_bins_and_transpose():
    bep = np.array([[-1.2, -0.2], [0.8, 5.0]], dtype=np.float32)  # [a, b]
    mask = np.array([[True, True], [True, False]])
    data = elevation_to_occupancy(bep, mask, -1.2, 0.8)
    # Row-major with row = b, column = a: [(a0,b0), (a1,b0), (a0,b1), (a1,b1)].
    assert data.dtype == np.int8 and data.tolist() == [0, 100, 50, -1]
    assert elevation_to_occupancy(np.full((1, 1), -9.0), np.ones((1, 1), bool), -1.2, 0.8).tolist() == [0]


def test_colour_ramp_and_yaw():
    rgb = colour_ramp(np.array([0.0, 1.5, 3.0, 99.0]), 0.0, 3.0)
    assert rgb.dtype == np.uint8 and rgb.shape == (4, 3)
    assert rgb[0].tolist() == [0, 0, 128] and rgb[-1].tolist() == rgb[2].tolist() == [128, 0, 0]
    assert rgb[1, 1] == 255 and rgb[1, 0] == rgb[1, 2]
    for yaw in (-3.0, -1.0, 0.0, 0.5, 2.9):
        assert yaw_from_quaternion(0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)) == pytest.approx(yaw)
    # Pitched body: heading is that of the x axis projected on the floor.
    half = math.radians(30) / 2  # 30 deg pitch about y, then yaw 1.0 about z
    qy = np.array([0.0, math.sin(half), 0.0, math.cos(half)])
    qz = np.array([0.0, 0.0, math.sin(0.5), math.cos(0.5)])
    x1, y1, z1, w1 = qz
    x2, y2, z2, w2 = qy
    q = (w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2, w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
         w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2, w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2)
    assert yaw_from_quaternion(*q) == pytest.approx(1.0)
