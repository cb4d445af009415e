"""The scenario node plays a dynamic scene as topics, and the perception node consumes it.

Both nodes run as their own processes (as `ros2 run` starts them) in a
namespace of their own; the test process subscribes like RViz would.
"""
from __future__ import annotations

import math
import os
import random
import sys
import time

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2

from demos_ros.core.body.model import BodyModel
from demos_ros.core.perception.cloud import voxel_downsample_indices
from demos_ros.core.procedural.pedestrian import Pedestrians
from demos_ros.core.world.config import WorldConfig
from demos_ros.core.world.scan import scan_points
from demos_ros.core.world.scenarios import build_scenario
from demos_ros.ros import qos
from demos_ros.ros.pointcloud2 import read_points
from demos_ros.ros.scenario_node import path_pose_at

import ros_processes

NS = f"/scenario_test_{os.getpid()}_{random.randrange(1 << 30)}"
SCENARIO, SEED = "person_crossing", 0
START_TIME = 3.0  # s: the crossing person starts walking at about 3 s


def start(module: str, *ros_args: str) -> ros_processes.NodeProcess:
    return ros_processes.start([sys.executable, "-m", module, "--ros-args", "-r", f"__ns:={NS}", *ros_args])


def test_path_pose_at_walks_the_polyline():
    pts = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    yaw = np.array([0.0, math.pi / 4, math.pi / 2])
    z = np.array([0.0, 0.2, 0.2])                        # a ramp up, then flat
    xyz, psi = path_pose_at(pts, yaw, z, 1.0)
    np.testing.assert_allclose(xyz, [1.0, 0.0, 0.1])
    np.testing.assert_allclose(psi, math.pi / 8)
    np.testing.assert_allclose(path_pose_at(pts, yaw, z, 3.0)[0], [2.0, 1.0, 0.2])
    np.testing.assert_allclose(path_pose_at(pts, yaw, z, -5.0)[0], [0.0, 0.0, 0.0])   # waits at the start
    np.testing.assert_allclose(path_pose_at(pts, yaw, z, 99.0)[0], [2.0, 2.0, 0.2])   # stops at the end


def test_path_pose_at_turns_the_short_way_round():
    pts = np.array([[0.0, 0.0], [1.0, 0.0]])
    yaw = np.array([math.radians(170), math.radians(-170)])   # 20 degrees apart across +-180
    _, psi = path_pose_at(pts, yaw, np.zeros(2), 0.5)
    assert math.isclose(math.cos(psi), -1.0, abs_tol=1e-9)


def test_floor_height_is_taken_at_the_arc_length_of_the_body():
    """Unevenly spaced points: the height follows the distance walked, not the point index."""
    pts = np.array([[0.0, 0.0], [0.1, 0.0], [4.0, 0.0]])
    z = np.array([0.0, 0.0, 0.39])                           # flat for 0.1 m, then rising 0.1 m per metre
    xyz, _ = path_pose_at(pts, np.zeros(3), z, 2.05)
    np.testing.assert_allclose(xyz[2], 0.195)


def run_node(*ros_args: str) -> tuple[int, str]:
    proc = start("demos_ros.ros.scenario_node", *ros_args)
    code = proc.proc.wait(timeout=120)
    return code, proc.log()


def test_unknown_scenario_is_a_clear_error_and_exit_status_2():
    code, log = run_node("-p", "scenario:=bogus")
    assert code == 2, log
    assert "cannot build the scenario: unknown scenario 'bogus'; choose one of" in log and "person_crossing" in log
    assert "Traceback" not in log


def test_out_of_range_parameter_is_a_clear_error_and_exit_status_2():
    code, log = run_node("-p", "rate_hz:=500.0")
    assert code == 2, log
    assert "bad parameter" in log and "rate_hz" in log and "Traceback" not in log


def test_scenario_stream_feeds_the_perception_node():
    scenario_proc = start("demos_ros.ros.scenario_node", "-p", f"scenario:={SCENARIO}", "-p", f"seed:={SEED}",
                          "-p", "loop:=false", "-p", f"start_time:={START_TIME}")
    perception_proc = start("demos_ros.ros.perception_node", "-r", "cloud:=cloud")
    clouds, poses, goals, grids = [], [], [], []
    try:
        with rclpy.init():
            node = Node("scenario_observer", namespace=NS)
            node.create_subscription(PointCloud2, "cloud", clouds.append, qos.sensor_data(depth=50))
            node.create_subscription(PoseStamped, "body_pose", poses.append, qos.reliable(depth=100))
            node.create_subscription(PoseStamped, "goal_pose", goals.append, qos.latched())
            node.create_subscription(OccupancyGrid, "perception/bev_elevation", grids.append, qos.reliable())
            deadline = time.monotonic() + 60.0
            def cloud_span() -> float:  # seconds between the first and the last cloud received
                stamp = lambda c: c.header.stamp.sec + 1e-9 * c.header.stamp.nanosec  # noqa: E731
                return stamp(clouds[-1]) - stamp(clouds[0]) if clouds else 0.0

            # clouds are large and best effort: wait for two that are at least 0.5 s apart
            while time.monotonic() < deadline and (len(poses) < 45 or len(grids) < 5 or not goals
                                                   or cloud_span() < 0.5):
                if scenario_proc.poll() is not None or perception_proc.poll() is not None:
                    break
                rclpy.spin_once(node, timeout_sec=0.1)
            node.destroy_node()
    finally:
        codes = scenario_proc.stop(), perception_proc.stop()
    assert len(poses) >= 45 and clouds and goals, \
        f"poses {len(poses)} clouds {len(clouds)} goals {len(goals)}\n{scenario_proc.log()}"
    assert len(grids) >= 5, f"no perception maps from the scenario stream:\n{perception_proc.log()}"
    assert codes == (0, 0), scenario_proc.log(1500) + perception_proc.log(1500)

    scenario = build_scenario(SCENARIO, SEED, WorldConfig.from_config(), Pedestrians(BodyModel.from_config()))
    # the reference body advances by body_speed / rate per frame along the planned path
    xy = np.array([[p.pose.position.x, p.pose.position.y] for p in poses])
    steps = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    moving = steps[steps > 1e-6]
    np.testing.assert_allclose(np.median(moving), scenario.body_speed / 30.0, rtol=0.05)
    # the first pose received lies on the path, at least start_time's walk from its start (how much
    # further depends on how long discovery took, so only the lower bound is checked)
    path = scenario.reference_path
    s = np.linspace(0.0, float(path.length), 4000)
    on_path = np.array([path_pose_at(path.points, path.yaw, path.z, d)[0][:2] for d in s])  # (4000, 2)
    nearest = int(np.argmin(np.linalg.norm(on_path - xy[0], axis=1)))
    assert np.linalg.norm(on_path[nearest] - xy[0]) < 0.02
    assert s[nearest] >= scenario.body_speed * START_TIME - 0.02
    g = goals[-1].pose.position
    np.testing.assert_allclose([g.x, g.y], scenario.goal[:2], atol=1e-6)
    # the cloud is the static scan plus the person, who walks from 2.9 s to 5.8 s: it changes
    assert len(clouds) >= 2
    static = scan_points(scenario.scene, WorldConfig.from_config().scan, SEED)
    static_n = len(voxel_downsample_indices(static[:, 0], static[:, 1], static[:, 2], 0.05))  # cloud_voxel default
    counts = [len(read_points(c)) for c in clouds]
    assert min(counts) >= static_n and max(counts) < len(static)
    first, last = read_points(clouds[0]).xyz(), read_points(clouds[-1]).xyz()
    assert not (first.shape == last.shape and np.array_equal(first, last))
    assert all(c.header.frame_id == "map" for c in clouds)
