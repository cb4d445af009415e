"""The synthesis node in its own process: the 30 Hz body stream, goals, reset, frames, several bodies.

The test process publishes a furnished floor (test/synthesis_scenes.py) as a PointCloud2
over DDS (loopback, own domain id from conftest) and goals like RViz's "2D Goal Pose";
it counts the node's BodyFrames over a window (no timing asserts on single periods),
reads its diagnostics and calls its reset service.  One test runs the shipped weights
(the body walks to a goal); the others use a tiny untrained network set.
"""
from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import PoseWithCovarianceStamped
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from demos_ros.ros.frames import parse_transform
from nets_samples import save_tiny_set
from synthesis_node_driver import STARTUP_S, Observer, namespace, pose, start_node
from synthesis_scenes import furnished_cloud

CLOUD = furnished_cloud()                       # 6 x 6 m floor at z = 0, BOX ahead at x 0.4..1.0
START = (-1.5, 0.0, 0.0)
# The stream must keep coming; its rate on this shared 2-core machine (7 parallel jobs) is measured by
# bench/node.py, not asserted here (under the suite's load a process gets a fifth of a core): 5 Hz
# over a 2 s window is the floor.
MIN_IN_2S = 10
CAMERA = [0.3, -0.2, 1.2, -0.5, 0.5, -0.5, 0.5]  # y-down z-forward optical frame 1.2 m up, looking along +x


@pytest.fixture(scope="module")
def tiny_weights(tmp_path_factory):
    return save_tiny_set(tmp_path_factory.mktemp("tiny_set"), manifest=True)


def _start_args(start=START):
    return ["-p", f"start:=[{start[0]}, {start[1]}, {start[2]}]"]


def test_shipped_weights_stream_30_hz_walk_to_a_goal_reset_and_move_camera_clouds():
    ns = namespace("synthesis_node_test")
    proc = start_node(ns, *_start_args(), "-p", f"transform.camera_optical:={CAMERA}")
    tf = parse_transform("camera_optical", CAMERA)
    in_camera = ((CLOUD - tf.t) @ tf.R).astype(np.float32)           # p_c = R^T (p_w - t)
    try:
        with rclpy.init():
            obs = Observer(ns)
            cloud = lambda: obs.publish_cloud(CLOUD)  # noqa: E731
            assert obs.spin_until(lambda: len(obs.bodies) > 0, STARTUP_S, proc, every=cloud), proc.log()
            obs.spin_for(3.0, every=cloud)
            window = obs.bodies_received_in(2.0)
            assert window >= MIN_IN_2S, f"{window} BodyFrames in 2 s (30 Hz is 60)\n{proc.log()}"
            b = obs.bodies[0]                                            # placed at start, on the floor
            assert b.header.frame_id == "map" and b.body_id == "demos_0" and len(b.joints) == 55 * 3
            assert abs(b.root_pose.position.x - START[0]) < 0.3 and 0.6 < b.root_pose.position.z < 1.2
            assert obs.markers and obs.paths and obs.points and obs.motions
            kinds = {(m.ns, m.type) for arr in obs.markers for m in arr.markers}
            assert {("skeleton", 5), ("state", 9), ("mesh", 11)} <= kinds          # LINE_LIST, TEXT, TRIANGLE_LIST
            assert len(obs.motions[-1].frames) == 60 and len(obs.paths[-1].poses) == 60

            # a goal 0.1 m from where the body is now is reached within a few ticks, whatever the
            # networks' walking speed: the event and the diagnostics are what this checks
            here = obs.bodies[-1].root_pose.position
            goal = (here.x + 0.1, here.y)
            obs.goal_pubs[""].publish(pose("map", *goal))
            reached = lambda: (obs.last_diag("demos_0") or {}).get("goal_status") == "REACHED"  # noqa: E731
            assert obs.spin_until(reached, 20.0, proc, every=cloud), \
                f"{obs.last_diag('demos_0')}\n{proc.log()}"
            d = obs.last_diag("demos_0")
            assert int(d["goals_reached"]) >= 1 and "goal reached" in d["last_event"]
            assert "demos_0: goal reached at tick" in proc.log(100000)
            assert np.hypot(obs.bodies[-1].root_pose.position.x - goal[0],
                            obs.bodies[-1].root_pose.position.y - goal[1]) < 0.5
            main = obs.last_diag("synthesis")
            assert float(main["rate_hz_achieved"]) >= MIN_IN_2S / 2 and float(main["cloud_age_s"]) < 1.0, main

            # clouds from a camera frame are moved by its static transform: after a reset the body
            # stands on the transformed floor (an untransformed cloud has no horizontal floor at z = 0)
            camera = lambda: obs.publish_cloud(in_camera, "camera_optical")  # noqa: E731
            obs.spin_until(lambda: (obs.last_diag("synthesis") or {}).get("cloud_frame") == "camera_optical",
                           10.0, proc, every=camera)
            assert obs.last_diag("synthesis")["cloud_frame"] == "camera_optical"
            res = obs.reset()
            assert res is not None and res.success, res
            n = len(obs.bodies)
            obs.spin_for(1.5, every=camera)
            back = obs.bodies[-1].root_pose.position
            assert len(obs.bodies) > n and abs(back.x - START[0]) < 0.3 and abs(back.y - START[1]) < 0.3, back
            assert 0.6 < back.z < 1.2, back
            assert (obs.last_diag("demos_0") or {}).get("goal_status") != "REACHED"
            obs.close()
    finally:
        code = proc.stop()
    assert code == 0, proc.log()
    assert "Traceback" not in proc.log(100000)


def test_two_bodies_have_their_own_goal_topics(tiny_weights):
    ns = namespace("synthesis_node_two")
    proc = start_node(ns, "-p", f"weights_dir:={tiny_weights}", "-p", "bodies:=['alice', 'bob']",
                      "-p", "start:=[-1.5, 0.0, 0.0, -1.5, -1.5, 0.0]", "-p", "realtime_priority:=10")
    try:
        with rclpy.init():
            obs = Observer(ns, bodies=("alice", "bob"))
            cloud = lambda: obs.publish_cloud(CLOUD)  # noqa: E731
            assert obs.spin_until(lambda: len(obs.bodies) > 2, STARTUP_S, proc, every=cloud), proc.log()
            obs.spin_for(2.5, every=cloud)
            for body in ("alice", "bob"):
                assert obs.bodies_received_in(2.0, body) >= MIN_IN_2S, (body, proc.log())
            # the timer thread at SCHED_FIFO 10 where the user may (root, CAP_SYS_NICE, rtprio), else a warning
            policy = obs.last_diag("synthesis")["scheduling"]
            assert policy == "SCHED_FIFO 10" or (
                policy == "SCHED_OTHER" and "cannot run the timer thread at SCHED_FIFO priority 10" in proc.log()), \
                (policy, proc.log())
            obs.goal_pubs["bob"].publish(pose("map", 0.0, -1.5))
            obs.spin_until(lambda: "goal (0.00, -1.50) accepted" in proc.log(100000), 10.0, proc, every=cloud)
            obs.spin_for(1.5, every=cloud)
            goal_bob = [float(v) for v in obs.last_diag("bob")["goal"].split()]
            assert math.hypot(goal_bob[0] - 0.0, goal_bob[1] + 1.5) < 0.5, (goal_bob, proc.log())
            starts = {m.body_id: m for m in obs.bodies[:2]}
            assert set(starts) == {"alice", "bob"}

            # RViz's 2D Pose Estimate on alice's topic places alice; bob stays where he was
            bob_before = [m for m in obs.bodies if m.body_id == "bob"][-1].root_pose.position
            placed = PoseWithCovarianceStamped(header=pose("map", 0.0, 1.5).header)
            placed.pose.pose = pose("map", 0.0, 1.5, math.pi / 2).pose
            obs.initial_pubs["alice"].publish(placed)
            assert obs.spin_until(lambda: "alice: placed at x=0.00 y=1.50" in proc.log(100000), 10.0, proc,
                                  every=cloud), proc.log()
            obs.spin_for(0.5, every=cloud)
            alice = [m for m in obs.bodies if m.body_id == "alice"][-1].root_pose.position
            bob = [m for m in obs.bodies if m.body_id == "bob"][-1].root_pose.position
            assert math.hypot(alice.x - 0.0, alice.y - 1.5) < 0.5, alice
            assert math.hypot(bob.x - bob_before.x, bob.y - bob_before.y) < 0.5, (bob, bob_before)
            obs.close()
    finally:
        code = proc.stop()
    assert code == 0, proc.log()


def test_unknown_frames_bad_goals_a_dead_cloud_publisher_and_bad_parameter_changes(tiny_weights):
    ns = namespace("synthesis_node_frames")
    proc = start_node(ns, *_start_args(), "-p", f"weights_dir:={tiny_weights}", "-p", "cloud_timeout_s:=0.5")
    try:
        with rclpy.init():
            obs = Observer(ns)
            cloud = lambda: obs.publish_cloud(CLOUD)  # noqa: E731
            assert obs.spin_until(lambda: len(obs.bodies) > 0, STARTUP_S, proc, every=cloud), proc.log()
            lidar = lambda: obs.publish_cloud(CLOUD + 5.0, "lidar")  # noqa: E731
            obs.spin_for(1.5, every=lidar)
            obs.goal_pubs[""].publish(pose("map", float("nan"), 0.0))
            obs.goal_pubs[""].publish(pose("lidar", 1.0, 1.0))
            obs.goal_pubs[""].publish(pose("map", 40.0, 40.0))          # outside the scan: refused
            obs.spin_for(1.5)
            log = proc.log(100000)
            assert "frame 'lidar' is neither the world frame" in log and "transform.lidar" in log
            assert "ignored a goal" in log and "not finite" in log
            assert "refused" in log
            assert obs.bodies_received_in(2.0) >= MIN_IN_2S, log
            assert obs.last_diag("synthesis")["cloud_frame"] == "map"     # the lidar clouds never replaced it

            # the cloud publisher is gone (no cloud since the lidar ones): the last cloud stays, its age is reported
            obs.spin_for(2.0)
            main = obs.last_diag("synthesis")
            assert float(main["cloud_age_s"]) > 1.0 and "old" in main["_message"] and main["_level"] == 1, main
            assert obs.bodies_received_in(2.0) >= MIN_IN_2S

            # parameters are validated on change
            client = AsyncParameterClient(obs.node, f"{ns}/synthesis_node")
            assert client.wait_for_services(timeout_sec=10.0)
            results = {}
            for name, value in (("start", [1.0, 2.0]), ("rate_hz", 500.0), ("bodies", ["x"]), ("mesh_rate_hz", 5.0)):
                fut = client.set_parameters([Parameter(name, value=value)])
                rclpy.spin_until_future_complete(obs.node, fut, timeout_sec=10.0)
                results[name] = fut.result().results[0]
            assert not results["start"].successful and "3 finite numbers" in results["start"].reason
            assert not results["rate_hz"].successful and not results["bodies"].successful
            assert results["mesh_rate_hz"].successful
            obs.close()
    finally:
        code = proc.stop()
    assert code == 0, proc.log()


@pytest.mark.parametrize("damage", ["missing", "corrupt"])
def test_missing_or_corrupt_weights_are_a_startup_error_naming_the_file(tiny_weights, tmp_path, damage):
    d = tmp_path / "weights"
    shutil.copytree(tiny_weights, d)
    target = d / "posenet.pt"
    if damage == "missing":
        target.unlink()
    else:
        target.write_bytes(b"not a checkpoint")
    (d / "SHA256SUMS").unlink()                       # the file itself must be named, not only the manifest
    proc = start_node(namespace("synthesis_node_weights"), "-p", f"weights_dir:={d}")
    code = proc.proc.wait(timeout=120)
    log = proc.log()
    assert code == 2, log
    assert "cannot load the networks" in log and str(target) in log and "Traceback" not in log


def test_bad_parameters_are_a_startup_error():
    proc = start_node(namespace("synthesis_node_params"), "-p", "bodies:=['a', 'a']")
    code = proc.proc.wait(timeout=120)
    assert code == 2 and "bad parameter" in proc.log() and "distinct" in proc.log(), proc.log()


def test_the_shipped_parameter_file_is_read(tmp_path):
    """config/ros/synthesis_node.yaml parses and its values reach the node (here: up to the weights)."""
    params = Path(__file__).resolve().parents[1] / "config" / "ros" / "synthesis_node.yaml"
    proc = start_node(namespace("synthesis_node_yaml"), "--params-file", str(params),
                      "-p", f"weights_dir:={tmp_path / 'none'}")
    code = proc.proc.wait(timeout=120)
    assert code == 2 and f"checkpoint directory {tmp_path / 'none'} does not exist" in proc.log(), proc.log()
