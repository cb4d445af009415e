#!/usr/bin/env python3
"""Headless demo: a synthesised human walks through a dynamic scenario while a person crosses its path.

Starts ``synthesis_node`` (the DEMOS loop with the shipped networks, 30 Hz SMPL-X bodies)
and ``scenario_node`` (a procedural scanned scene with moving people or vehicles, a start
and a goal) as separate processes, the way ``ros2 launch demos_ros demo.launch.py`` does on
a full ROS install.  The body starts at the scenario's start (the node's ``start``
parameter) and the scenario's goal reaches the node's ``goal_pose`` as an RViz user's
"2D Goal Pose" would, once the node listens; every topic is recorded into a
rosbag2 (MCAP) for ``ros2 bag play`` + RViz elsewhere.  Then, from the bag alone
(:mod:`demos_ros.ros.bag_video`), it renders ``body.mp4`` (the synthesised body in the
scene, moving points in red) and prints the run's summary: the rate the body stream
achieved, the node's tick time p99, collisions with the moving points, goal reached.

    .venv/bin/python tools/demo.py [--scenario person_crossing] [--seconds 20] [--out out/demo]
                                   [--every 2] [--max-frames 200] [--no-video]

Every process runs with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, a domain id of its own
(random unless ROS_DOMAIN_ID is set) and the Fast DDS profile config/ros/fastdds_shm.xml
(unless FASTDDS_DEFAULT_PROFILES_FILE is set), as the launch files do: without it most of
the ≈1.7 MB clouds are lost.  The scenario's own scripted reference body (``body_pose``) is
recorded too; it is not the synthesised one.
"""
from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
TRANSPORT_PROFILE = REPO / "config" / "ros" / "fastdds_shm.xml"
STARTUP_TIMEOUT_S = 180.0  # until the synthesised body streams (networks loaded and traced, first cloud prepared)
SCENARIO_GOAL = "scenario/goal_pose"  # the scenario's goal, relayed to the node's goal_pose once it listens

TOPICS = {  # relative to the demo namespace: (type, QoS of the recorder's subscription)
    "cloud": ("sensor_msgs/msg/PointCloud2", "sensor"),
    "body_pose": ("geometry_msgs/msg/PoseStamped", "reliable"),
    SCENARIO_GOAL: ("geometry_msgs/msg/PoseStamped", "latched"),
    "goal_pose": ("geometry_msgs/msg/PoseStamped", "reliable"),
    "body": ("demos_ros/msg/BodyFrame", "reliable"),
    "motion": ("demos_ros/msg/Motion", "reliable"),
    "path": ("nav_msgs/msg/Path", "reliable"),
    "markers": ("visualization_msgs/msg/MarkerArray", "reliable"),
    "body_points": ("sensor_msgs/msg/PointCloud2", "reliable"),
    "diagnostics": ("diagnostic_msgs/msg/DiagnosticArray", "reliable"),
}
REQUIRED = ("cloud", "body", "markers", "path", "diagnostics")   # a demo without these failed


def _stop(procs) -> None:
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGINT)
    for p in procs:
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default="person_crossing")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--seconds", type=float, default=20.0,
                    help="how long to record once the synthesised body streams")
    ap.add_argument("--out", type=Path, default=REPO / "out" / "demo")
    ap.add_argument("--every", type=int, default=2, help="draw every n-th body frame into the video")
    ap.add_argument("--max-frames", type=int, default=200, help="at most this many video frames")
    ap.add_argument("--no-video", action="store_true", help="summary only (no MP4)")
    args = ap.parse_args()

    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(1, 100)))
    os.environ.setdefault("FASTDDS_DEFAULT_PROFILES_FILE", str(TRANSPORT_PROFILE))
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH", "")) if p)
    sys.path.insert(0, str(REPO))                     # this checkout's demos_ros (its msg/ merged from the install)

    import importlib

    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.node import Node
    from rosbags.rosbag2 import StoragePlugin, Writer

    from demos_ros.ros import qos
    from demos_ros.ros.bag_types import project_typestore

    from demos_ros.core.body.model import BodyModel
    from demos_ros.core.procedural.config import MotionConfig
    from demos_ros.core.procedural.pedestrian import Pedestrians
    from demos_ros.core.world.config import WorldConfig
    from demos_ros.core.world.scenarios import WITH_PEOPLE, ScenarioError, build_scenario

    world = WorldConfig()
    try:
        people = Pedestrians(BodyModel.from_config(), MotionConfig(), world.dynamic.density) \
            if args.scenario in WITH_PEOPLE else None
        x, y, yaw = build_scenario(args.scenario, args.seed, world, people=people).start
    except ScenarioError as exc:
        print(f"demo: {exc}", file=sys.stderr)
        return 2
    ns = "/demo"
    node_params = REPO / "config" / "ros" / "synthesis_node.yaml"
    synthesis = subprocess.Popen([sys.executable, "-m", "demos_ros.ros.synthesis_node", "--ros-args",
                                  "-r", f"__ns:={ns}", "--params-file", str(node_params),
                                  "-p", f"start:=[{x:.4f}, {y:.4f}, {yaw:.4f}]"], start_new_session=True)
    procs = [synthesis]
    print(f"demo: scenario '{args.scenario}' seed {args.seed}, ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']}, "
          f"Fast DDS profile {os.environ['FASTDDS_DEFAULT_PROFILES_FILE']}", flush=True)

    bag_dir = args.out / f"{args.scenario}_{args.seed}"
    if bag_dir.exists():
        shutil.rmtree(bag_dir)
    bag_dir.parent.mkdir(parents=True, exist_ok=True)
    writer = Writer(bag_dir, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    typestore = project_typestore()
    counts = {t: 0 for t in TOPICS}
    sizes = {t: 0 for t in TOPICS}
    elapsed = 0.0
    try:
        with rclpy.init():
            node = Node("demo_recorder", namespace=ns)
            profiles = {"sensor": qos.sensor_data(depth=10), "reliable": qos.reliable(depth=100),
                        "latched": qos.latched()}
            connections = {}
            for topic, (msgtype, profile) in TOPICS.items():
                pkg, _, name = msgtype.split("/")
                cls = getattr(importlib.import_module(f"{pkg}.msg"), name)
                connections[topic] = writer.add_connection(f"{ns}/{topic}", msgtype, typestore=typestore)

                def on_raw(raw: bytes, topic=topic) -> None:
                    counts[topic] += 1
                    sizes[topic] += len(raw)
                    writer.write(connections[topic], time.time_ns(), raw)

                node.create_subscription(cls, topic, on_raw, profiles[profile], raw=True)
            # The scenario's goal, as a user sets it in RViz ("2D Goal Pose"), each time it changes.
            relay = {"goal": None, "sent_goal": None}
            node.create_subscription(PoseStamped, SCENARIO_GOAL, lambda m: relay.update(goal=m), qos.latched())
            goal_pub = node.create_publisher(PoseStamped, "goal_pose", qos.reliable())

            def listening(topic: str) -> bool:
                return any(i.node_name == "synthesis_node"
                           for i in node.get_subscriptions_info_by_topic(f"{ns}/{topic}"))

            def forward() -> None:
                goal = relay["goal"]
                if goal is not None and goal is not relay["sent_goal"] and listening("goal_pose"):
                    goal_pub.publish(goal)
                    relay["sent_goal"] = goal

            def spin_until(done, timeout: float) -> bool:
                deadline = time.monotonic() + timeout
                while not done() and time.monotonic() < deadline and all(p.poll() is None for p in procs):
                    rclpy.spin_once(node, timeout_sec=0.05)
                    forward()
                return done()

            # The node listens before the scenario publishes its goal and first cloud.
            if spin_until(lambda: listening("goal_pose") and listening("cloud"), STARTUP_TIMEOUT_S):
                procs.append(subprocess.Popen(
                    [sys.executable, "-m", "demos_ros.ros.scenario_node", "--ros-args", "-r", f"__ns:={ns}",
                     "-r", f"goal_pose:={SCENARIO_GOAL}", "-p", f"scenario:={args.scenario}",
                     "-p", f"seed:={args.seed}"], start_new_session=True))
                print(f"demo: synthesis_node pid {synthesis.pid}, scenario_node pid {procs[-1].pid}", flush=True)
                spin_until(lambda: counts["body"] > 0 and relay["sent_goal"] is not None, STARTUP_TIMEOUT_S)
            startup = dict(counts), dict(sizes)
            start = time.monotonic()
            if counts["body"] > 0:
                spin_until(lambda: time.monotonic() - start >= args.seconds, args.seconds + 5.0)
            elapsed = time.monotonic() - start
            node.destroy_node()
    finally:
        _stop(procs)
        writer.close()

    print(f"\nrecorded {elapsed:.1f} s once the body streamed\n{'topic':<28}{'messages':>9}{'rate (Hz)':>11}"
          f"{'MB/s':>8}")
    for topic in TOPICS:
        n = counts[topic] - startup[0][topic]
        mb = (sizes[topic] - startup[1][topic]) / 1e6
        print(f"{ns + '/' + topic:<28}{counts[topic]:>9}{n / max(elapsed, 1e-9):>11.1f}{mb / max(elapsed, 1e-9):>8.2f}")
    print(f"\nbag: {bag_dir} (MCAP; play with `ros2 bag play {bag_dir}` and open config/rviz/synthesis.rviz "
          f"with topics under {ns})")
    failed = [p.returncode for p in procs if p.returncode not in (0, None, -signal.SIGINT)]
    missing = [t for t in REQUIRED if counts[t] == 0]
    if failed or missing or len(procs) < 2:
        print(f"demo FAILED: exit codes {failed}, topics without messages {missing}"
              + ("" if len(procs) == 2 else "; synthesis_node never subscribed to its inputs"), file=sys.stderr)
        return 1
    # Everything below reads the bag only.
    out_dir = args.out / f"{args.scenario}_{args.seed}_video"
    cmd = [sys.executable, "-m", "demos_ros.ros.bag_video", str(bag_dir), "--out", str(out_dir),
           "--every", str(args.every), "--max-frames", str(args.max_frames)] + (["--no-video"] if args.no_video else [])
    print(f"\nsummary of the bag -> {out_dir}", flush=True)
    rc = subprocess.call(cmd, stdout=subprocess.DEVNULL)
    if rc != 0:
        print(f"demo FAILED: bag_video exited with {rc}", file=sys.stderr)
        return 1
    summary = json.loads((out_dir / "summary.json").read_text())
    body = next(iter(summary["bodies"].values()))
    node_report = summary.get("node", {})
    col = summary.get("collisions") or {}
    goals = summary["goal_reached"]
    print(f"rate achieved  {body['rate_hz']:.2f} Hz by the body stamps ({body['rate_hz_received']:.2f} Hz received), "
          f"{body['missed_ticks']} missed ticks, period p99 {body['p99_period_ms']:.1f} ms")
    print(f"tick time      p50 {node_report.get('tick_ms_p50', float('nan')):.1f} ms, "
          f"p99 {node_report.get('tick_ms_p99', float('nan')):.1f} ms (node's last 300 ticks)")
    print(f"collisions     {col.get('collision_frames', 0)} of {col.get('frames_checked', 0)} frames checked "
          f"within {100 * col.get('distance_m', 0.05):.0f} cm of a moving point")
    print("goal reached   " + (", ".join(f"at {g['t']:.1f} s" for g in goals) if goals else "no"))
    if not args.no_video:
        print(f"video          {summary['video']['path']} ({summary['video']['frames']} frames)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
