#!/usr/bin/env python3
"""Headless demo: a dynamic scenario streamed into the perception node, recorded to a bag.

Starts ``scenario_node`` (a procedural scanned scene with moving people or
vehicles and a scripted reference body) and ``perception_node`` (SAP + BEP
maps) as separate processes, the way ``ros2 launch demos_ros demo.launch.py``
does on a full ROS install, records every topic into a rosbag2 (MCAP) for
``ros2 bag play`` + RViz elsewhere, and prints the rate and size of each topic; then
synthesises the scenario's motion offline with the shipped networks
(``python -m demos_ros.core.synthesis``: motion.npz, motion.mp4, summary.json under
``OUT/<scenario>_<seed>_synthesis``; ``--no-synthesis`` skips it).

    .venv/bin/python tools/demo.py [--scenario person_crossing] [--seconds 10] [--out out/demo]

Every process runs with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, a domain id
of its own (random unless ROS_DOMAIN_ID is set) and the Fast DDS profile
config/ros/fastdds_shm.xml (unless FASTDDS_DEFAULT_PROFILES_FILE is set), as
the launch files do: without it most of the ≈1.7 MB clouds are lost.
"""
from __future__ import annotations

import argparse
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
STARTUP_TIMEOUT_S = 60.0  # until every topic has delivered a first message

TOPICS = {  # relative to the demo namespace: (type, QoS)
    "cloud": ("sensor_msgs/msg/PointCloud2", "sensor"),
    "body_pose": ("geometry_msgs/msg/PoseStamped", "reliable"),
    "goal_pose": ("geometry_msgs/msg/PoseStamped", "latched"),
    "perception/bev_elevation": ("nav_msgs/msg/OccupancyGrid", "reliable"),
    "perception/bev_points": ("sensor_msgs/msg/PointCloud2", "reliable"),
    "perception/sap_points": ("sensor_msgs/msg/PointCloud2", "reliable"),
}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default="person_crossing")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--seconds", type=float, default=10.0,
                    help="how long to record once every topic has delivered a first message")
    ap.add_argument("--out", type=Path, default=REPO / "out" / "demo")
    ap.add_argument("--no-bag", action="store_true", help="only print the rates")
    ap.add_argument("--no-synthesis", action="store_true",
                    help="skip the offline synthesis of the scenario with the shipped networks")
    ap.add_argument("--synthesis-seconds", type=float, default=8.0, help="length of the synthesised motion")
    args = ap.parse_args()

    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(1, 100)))
    os.environ.setdefault("FASTDDS_DEFAULT_PROFILES_FILE", str(TRANSPORT_PROFILE))
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH", "")) if p)

    import importlib

    import rclpy
    from rclpy.node import Node
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    from demos_ros.ros import qos

    ns = "/demo"
    procs = [
        subprocess.Popen([sys.executable, "-m", "demos_ros.ros.scenario_node", "--ros-args", "-r", f"__ns:={ns}",
                          "-p", f"scenario:={args.scenario}", "-p", f"seed:={args.seed}"],
                         start_new_session=True),
        subprocess.Popen([sys.executable, "-m", "demos_ros.ros.perception_node", "--ros-args", "-r", f"__ns:={ns}"],
                         start_new_session=True),
    ]
    print(f"demo: scenario '{args.scenario}' seed {args.seed}, ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']}, "
          f"Fast DDS profile {os.environ['FASTDDS_DEFAULT_PROFILES_FILE']}, pids {[p.pid for p in procs]}",
          flush=True)

    bag_dir = args.out / f"{args.scenario}_{args.seed}"
    counts = {t: 0 for t in TOPICS}
    sizes = {t: 0 for t in TOPICS}
    writer = None
    if not args.no_bag:
        if bag_dir.exists():
            shutil.rmtree(bag_dir)
        bag_dir.parent.mkdir(parents=True, exist_ok=True)
        writer = Writer(bag_dir, version=9, storage_plugin=StoragePlugin.MCAP)
        writer.open()
    typestore = get_typestore(Stores.ROS2_KILTED)
    connections = {}
    try:
        with rclpy.init():
            node = Node("demo_recorder", namespace=ns)
            profiles = {"sensor": qos.sensor_data(depth=10), "reliable": qos.reliable(depth=50),
                        "latched": qos.latched()}
            for topic, (msgtype, profile) in TOPICS.items():
                pkg, _, name = msgtype.split("/")
                cls = getattr(importlib.import_module(f"{pkg}.msg"), name)
                if writer is not None:
                    connections[topic] = writer.add_connection(f"{ns}/{topic}", msgtype, typestore=typestore)

                def on_raw(raw: bytes, topic=topic) -> None:
                    now = time.time_ns()
                    counts[topic] += 1
                    sizes[topic] += len(raw)
                    if writer is not None:
                        writer.write(connections[topic], now, raw)

                node.create_subscription(cls, topic, on_raw, profiles[profile], raw=True)
            # Start-up (discovery, scene scan, first maps) is not part of the recording window.
            deadline = time.monotonic() + STARTUP_TIMEOUT_S
            while (any(counts[t] == 0 for t in TOPICS) and time.monotonic() < deadline
                   and all(p.poll() is None for p in procs)):
                rclpy.spin_once(node, timeout_sec=0.05)
            startup = dict(counts), dict(sizes)
            start = time.monotonic()
            while time.monotonic() - start < args.seconds and all(p.poll() is None for p in procs):
                rclpy.spin_once(node, timeout_sec=0.05)
            elapsed = time.monotonic() - start
            node.destroy_node()
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGINT)
        for p in procs:
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
        if writer is not None:
            writer.close()

    print(f"\nrecorded {elapsed:.1f} s after start-up\n{'topic':<34}{'messages':>9}{'rate (Hz)':>11}{'MB/s':>8}")
    for topic in TOPICS:
        n = counts[topic] - startup[0][topic]            # messages inside the recording window
        mb = (sizes[topic] - startup[1][topic]) / 1e6
        print(f"{ns + '/' + topic:<34}{counts[topic]:>9}{n / elapsed:>11.1f}{mb / elapsed:>8.2f}")
    if writer is not None:
        print(f"\nbag: {bag_dir} (MCAP; play with `ros2 bag play {bag_dir}` and open "
              f"config/rviz/perception.rviz with topics under {ns})")
    failed = [p.returncode for p in procs if p.returncode not in (0, None)]
    missing = [t for t in TOPICS if counts[t] == 0]
    if failed or missing:
        print(f"demo FAILED: exit codes {failed}, topics without messages {missing}", file=sys.stderr)
        return 1
    if args.no_synthesis:
        return 0
    # The same scenario with a synthesised body (offline, the shipped networks, no training).
    syn_dir = args.out / f"{args.scenario}_{args.seed}_synthesis"
    print(f"\nsynthesising {args.synthesis_seconds:.0f} s of motion in '{args.scenario}' with the shipped networks "
          f"-> {syn_dir}")
    rc = subprocess.call([sys.executable, "-m", "demos_ros.core.synthesis", "--scene", args.scenario,
                          "--seed", str(args.seed), "--seconds", str(args.synthesis_seconds), "--out", str(syn_dir),
                          "--every", "3"])
    if rc != 0:
        print(f"demo FAILED: the offline synthesis exited with {rc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
