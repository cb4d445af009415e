"""The perception node in its own process: published maps equal the core's output.

The test process publishes a known cloud and body pose over DDS (loopback,
own domain id from conftest), receives the node's OccupancyGrid and the two
PointCloud2 maps, decodes them with the encodings documented in
``demos_ros/ros/map_msgs.py`` (decoding written here, not the node's code) and
compares them with ``demos_ros.core.perception.perceive`` run here on the same
cloud and pose.  It also feeds bad input of several kinds (malformed clouds,
clouds with huge coordinates, NaN positions, quaternions that cannot be
normalised) and checks the node keeps publishing and reports every kind,
that best-effort pose publishers are heard, that a lying body gets its
heading, and that SIGINT/SIGTERM stop it with exit code 0.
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
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from demos_ros.core import rotations
from demos_ros.core.perception.cloud import SceneCloud
from demos_ros.core.perception.config import PerceptionConfig
from demos_ros.core.perception.pblsp import perceive
from demos_ros.ros import qos
from demos_ros.ros.log_throttle import CauseThrottle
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


def lying_pose_message(root, head_azimuth: float, frame="map"):
    """A body lying on its back (x axis up) with its head towards ``head_azimuth``.

    Returns (message, expected heading): from the head to the feet, azimuth + pi.
    """
    up = np.array([0.0, 0.0, 1.0])  # body x (forward) points at the sky
    head = np.array([math.cos(head_azimuth), math.sin(head_azimuth), 0.0])  # body z
    R = np.stack([up, np.cross(head, up), head], axis=1)  # (3, 3) columns x, y = z cross x, z
    w, x, y, z = (float(v) for v in rotations.matrix_to_quaternion(R))
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in root)
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = x, y, z, w
    return msg, math.remainder(head_azimuth + math.pi, 2 * math.pi)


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
    with ros_processes.context_node("perception_test_client", NS) as node:
        yield node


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
    assert values.max() <= 100
    # documented encoding: v = round(100 (B - lo) / (hi - lo)) clipped to 0..100, so
    # B = lo + v (hi - lo) / 100 to half a unit for B within [lo, hi]
    decoded = ELEV_LO + values * ((ELEV_HI - ELEV_LO) / 100.0)  # (M, M) elevation B of each bin
    want = np.clip(p.bep, ELEV_LO, ELEV_HI)[p.bep_mask]
    np.testing.assert_allclose(decoded[p.bep_mask], want, atol=0.5 * (ELEV_HI - ELEV_LO) / 100 + 1e-6)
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


def bad_clouds(header, pts):
    """Clouds the node must drop, one per kind of fault, and what its log says about each."""
    truncated = create_cloud(header, pts[:100])
    truncated.data = truncated.data[:-7]
    no_z = create_cloud(header, pts[:100])
    no_z.fields = no_z.fields[:2]
    # layout-valid clouds whose coordinates only a wrong byte order or offset gives
    huge_x = create_cloud(header, np.array([[0, 0, 0], [1e38, 0, 0]], np.float32))
    huge_z = create_cloud(header, np.array([[0, 0, 0], [0, 0, 1e19]], np.float32))
    return [truncated, no_z, huge_x, huge_z], ["'data'", "PointCloud2 'z'", "max_coordinate"]


def bad_poses(root):
    """Poses the node must ignore, and what its log says about them."""
    nan_position = pose_message(root, 0.4)
    nan_position.pose.position.x = float("nan")
    unnormalisable = pose_message(root, 0.4)  # finite, but its norm overflows
    o = unnormalisable.pose.orientation
    o.x, o.y, o.z, o.w = 1e200, 1e200, 0.0, 0.0
    zero = pose_message(root, 0.4)
    zero.pose.orientation.z = zero.pose.orientation.w = 0.0
    return [nan_position, unnormalisable, zero], ["pose position", "cannot be normalised"]


def test_published_maps_equal_core_output_and_survive_bad_input(client, tmp_path):
    log_path = tmp_path / "node.log"
    cfg = PerceptionConfig.from_config()
    pts = scene_points()
    header = Header(frame_id="map")
    cloud_msg = create_cloud(header, pts)
    scene = SceneCloud.from_points(pts[np.isfinite(pts).all(axis=1)], cfg)
    root1, yaw1 = np.array([0.3, -0.2, 0.95]), 0.4
    root2, yaw2 = np.array([-0.5, 1.0, 0.9]), -2.0
    root3 = np.array([0.2, 0.4, 0.6])  # lying on a bed, above the box top

    out = Outputs(client)
    reliable = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
    best_effort = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
    cloud_pub = client.create_publisher(PointCloud2, "cloud", reliable)
    pose_pub = client.create_publisher(PoseStamped, "body_pose", reliable)
    proc = start_node(log_path, "-p", "rate_hz:=20.0")
    try:
        def send(cloud, pose, publisher=pose_pub):
            def tick():
                cloud_pub.publish(cloud)
                publisher.publish(pose)
            return tick

        def grid_heading_is(heading):
            def done() -> bool:
                grid = out.latest.get("grid")
                return grid is not None and "bev" in out.latest and abs(math.remainder(
                    2.0 * math.atan2(grid.info.origin.orientation.z, grid.info.origin.orientation.w)
                    - heading, 2 * math.pi)) < 1e-3
            return done

        spin_until(client, lambda: out.all_after({}), STARTUP_S, "the first maps", log_path,
                   tick=send(cloud_msg, pose_message(root1, yaw1)))
        check_against_core(out, scene, root1, yaw1, cfg)

        # Bad input of every kind, a few rounds of each within one throttle period: each
        # is dropped, the previous scene and pose are kept, publishing goes on.
        clouds, cloud_reports = bad_clouds(header, pts)
        poses, pose_reports = bad_poses(root2)
        for _ in range(3):
            for msg in clouds:
                cloud_pub.publish(msg)
                spin_once(client, timeout_sec=0.02)
            for msg in poses:
                pose_pub.publish(msg)
                spin_once(client, timeout_sec=0.02)
        before = dict(out.count)
        spin_until(client, lambda: all(out.count[k] >= before[k] + 10 for k in before), 15.0,
                   "maps after bad input", log_path)
        assert proc.poll() is None, "node died on bad input"
        check_against_core(out, scene, root1, yaw1, cfg)  # previous scene and pose kept

        # A best-effort pose publisher is heard: its pose moves the maps.
        pose_pub_be = client.create_publisher(PoseStamped, "body_pose", best_effort)
        spin_until(client, grid_heading_is(yaw2), 15.0, "maps for the best-effort pose", log_path,
                   tick=send(cloud_msg, pose_message(root2, yaw2), pose_pub_be))
        seen = dict(out.count)
        spin_until(client, lambda: out.all_after(seen), 15.0, "one more set of maps", log_path)
        check_against_core(out, scene, root2, yaw2, cfg)

        # A lying body: the maps turn with its heading, from the head to the feet.
        lying, heading3 = lying_pose_message(root3, head_azimuth=0.5)
        spin_until(client, grid_heading_is(heading3), 15.0, "maps for the lying pose", log_path,
                   tick=send(cloud_msg, lying, pose_pub_be))
        seen = dict(out.count)
        spin_until(client, lambda: out.all_after(seen), 15.0, "one more set of maps", log_path)
        check_against_core(out, scene, root3, heading3, cfg)
    finally:
        rc = stop_node(proc, signal.SIGINT)
    log = log_path.read_text()
    assert rc == 0, f"exit code {rc} after SIGINT; log:\n{log}"
    assert "Traceback" not in log, log
    assert "dropped a malformed cloud" in log, log
    assert "ignored a body pose" in log, log
    for report in cloud_reports + pose_reports:  # throttled per cause: every kind is reported
        assert report in log, f"no log line for {report!r}; log:\n{log}"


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


# ---------------------------------------------------------------- node parts


def test_log_throttle_is_per_cause_and_counts_held_lines():
    now = [0.0]
    throttle = CauseThrottle(5.0, clock=lambda: now[0])
    assert throttle.admit(("cloud", "data")) == 0
    assert throttle.admit(("cloud", "z")) == 0  # another cause is not held back by the first
    assert throttle.admit(("cloud", "data")) is None
    now[0] = 4.9
    assert throttle.admit(("cloud", "data")) is None
    assert throttle.admit(("pose", "orientation")) == 0
    now[0] = 5.0
    assert throttle.admit(("cloud", "data")) == 2  # two lines held back since the last one
    assert throttle.admit(("cloud", "z")) == 0
    assert throttle.admit(("cloud", "data")) is None
    with pytest.raises(ValueError, match="period_s"):
        CauseThrottle(-1.0)


def test_incompatible_publisher_events_name_the_policy():
    from rclpy.qos import QoSPolicyKind

    seen = []
    callbacks = qos.incompatible_publisher_events(lambda policy, count: seen.append((policy, count)))

    class Info:  # the fields of rclpy's QoSRequestedIncompatibleQoSInfo
        last_policy_kind = QoSPolicyKind.RELIABILITY
        total_count = 2
        total_count_change = 1

    callbacks.incompatible_qos(Info())
    assert seen == [("RELIABILITY", 2)]
