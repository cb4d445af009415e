"""Benchmark of bag_player's timing: how closely a subscriber receives a bag's recorded spacing.

    .venv/bin/python bench/bag_player.py [--json PATH] [--seconds 10] [--points 300000] [--rate 1.0]
                                         [--storage mcap|sqlite3] [--dir DIR]

A bag of ``--seconds`` of 30 Hz BodyFrames and 10 Hz scene clouds of
``--points`` points (x, y, z float32, as scenario_node and cloud_file_node
publish them) is written with rosbags into ``--dir`` (default: a temporary
directory), then played by ``bag_player`` as a process of its own at
``--rate``; this process subscribes as synthesis_node does (clouds best
effort, keep last 5) and stamps every receipt.  It reports per topic the
messages received of those recorded and the period error
|Δt_received − Δt_recorded / rate| between consecutive received messages
(median, p99, max, ms), plus the player's wall time.  Both processes run with
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, the shipped Fast DDS profile and the
domain ROS_DOMAIN_ID (else a random one).
"""
from __future__ import annotations

import argparse
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # run from a source checkout
sys.path.insert(0, str(REPO / "test"))
from _report import emit_json  # noqa: E402  (bench/_report.py)

import rclpy  # noqa: E402
from builtin_interfaces.msg import Time  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from rosbags.rosbag2 import StoragePlugin, Writer  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402

from demos_ros.msg import BodyFrame  # noqa: E402
from demos_ros.ros import qos  # noqa: E402
from demos_ros.ros.bag_types import project_typestore  # noqa: E402
from demos_ros.ros.body_msgs import frames_to_msgs  # noqa: E402
from demos_ros.ros.pointcloud2 import create_cloud  # noqa: E402
from test_body_messages import random_frames  # noqa: E402

BODY_HZ, CLOUD_HZ = 30.0, 10.0
T0 = 1_000 * 1_000_000_000
TOPICS = {"body": "/bench_bag/body", "cloud": "/bench_bag/cloud"}


def write_bag(path: Path, seconds: float, points: int,
              storage: StoragePlugin) -> tuple[dict[str, np.ndarray], dict[int, int]]:
    """Write the bag; the recorded times (ns) per topic and the position of each BodyFrame.frame_index."""
    store = project_typestore()
    n_body, n_cloud = int(seconds * BODY_HZ), int(seconds * CLOUD_HZ)
    bodies = frames_to_msgs(random_frames(n_body, seed=1), Time(sec=T0 // 1_000_000_000), "map", "demos_0")
    xyz = np.random.default_rng(0).uniform(-10, 10, size=(points, 3)).astype(np.float32)  # (N, 3)
    cloud_raw = serialize_message(create_cloud("map", xyz))
    times = {"body": T0 + (np.arange(n_body) * 1e9 / BODY_HZ).astype(np.int64),
             "cloud": T0 + (np.arange(n_cloud) * 1e9 / CLOUD_HZ).astype(np.int64)}
    with Writer(path, version=9, storage_plugin=storage) as w:
        c_body = w.add_connection(TOPICS["body"], "demos_ros/msg/BodyFrame", typestore=store)
        c_cloud = w.add_connection(TOPICS["cloud"], "sensor_msgs/msg/PointCloud2", typestore=store)
        records = [(int(t), c_body, serialize_message(m)) for t, m in zip(times["body"], bodies)]
        records += [(int(t), c_cloud, cloud_raw) for t in times["cloud"]]
        for t, conn, raw in sorted(records, key=lambda r: r[0]):
            w.write(conn, t, raw)
    return times, {int(m.frame_index): k for k, m in enumerate(bodies)}


def period_errors(received_s: list[float], recorded_ns: np.ndarray, indices: list[int], rate: float) -> dict:
    """Period error statistics (ms) over consecutive received messages."""
    if len(received_s) < 2:
        return {"received": len(received_s), "recorded": len(recorded_ns)}
    got = np.diff(np.asarray(received_s)) * 1e3                                    # (M-1,) ms
    want = np.diff(recorded_ns[np.asarray(indices)]) * 1e-6 / rate                 # (M-1,) ms
    err = np.abs(got - want)
    return {"received": len(received_s), "recorded": len(recorded_ns), "median_ms": float(np.median(err)),
            "p99_ms": float(np.percentile(err, 99)), "max_ms": float(err.max())}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--points", type=int, default=300_000)
    ap.add_argument("--rate", type=float, default=1.0)
    ap.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap")
    ap.add_argument("--dir", type=Path, default=None, help="where the bag is written (default: a temp dir)")
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args(argv)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(1, 100)))
    os.environ["FASTDDS_DEFAULT_PROFILES_FILE"] = str(REPO / "config" / "ros" / "fastdds_shm.xml")
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH", "")) if p)
    storage = StoragePlugin.MCAP if a.storage == "mcap" else StoragePlugin.SQLITE3
    with tempfile.TemporaryDirectory(dir=a.dir) as tmp:
        bag = Path(tmp) / "bag"
        t = time.monotonic()
        recorded, body_position = write_bag(bag, a.seconds, a.points, storage)
        write_s = time.monotonic() - t
        received: dict[str, list[float]] = {"body": [], "cloud": []}
        indices: dict[str, list[int]] = {"body": [], "cloud": []}
        with rclpy.init():
            node = Node("bag_player_bench")

            def on_body(m: BodyFrame) -> None:
                received["body"].append(time.monotonic())
                indices["body"].append(body_position[int(m.frame_index)])

            def on_cloud(m: PointCloud2) -> None:
                received["cloud"].append(time.monotonic())

            node.create_subscription(BodyFrame, TOPICS["body"], on_body, qos.reliable(depth=100))
            node.create_subscription(PointCloud2, TOPICS["cloud"], on_cloud, qos.sensor_data())
            proc = subprocess.Popen([sys.executable, "-m", "demos_ros.ros.bag_player", "--ros-args",
                                     "-p", f"bag:={bag}", "-p", f"rate:={a.rate}", "-p", "wait_for_subscribers:=true",
                                     "-p", "clock:=false"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                    text=True, start_new_session=True)
            started = None
            while proc.poll() is None:
                rclpy.spin_once(node, timeout_sec=0.01)
                if started is None and (received["body"] or received["cloud"]):
                    started = time.monotonic()
            for _ in range(50):
                rclpy.spin_once(node, timeout_sec=0.01)
            played_s = (max(received["body"][-1:] + received["cloud"][-1:]) - started) if started else None
            node.destroy_node()
        log = proc.stdout.read()
    # the clouds are all alike: take the received ones as the first M recorded (exact when none is lost)
    cloud_idx = list(range(len(received["cloud"])))
    results = {
        "seconds": a.seconds, "points": a.points, "rate": a.rate, "storage": a.storage,
        "cloud_megabytes": a.points * 12 / 1e6, "bag_write_s": write_s, "played_s": played_s,
        "exit_code": proc.returncode,
        "body": period_errors(received["body"], recorded["body"], indices["body"], a.rate),
        "cloud": period_errors(received["cloud"], recorded["cloud"], cloud_idx, a.rate),
    }
    print(f"bag_player: {a.seconds:g} s bag ({a.storage}), clouds of {a.points} points "
          f"({results['cloud_megabytes']:.1f} MB), rate {a.rate:g}; played in {played_s or 0:.2f} s, "
          f"exit code {proc.returncode}")
    print(f"{'topic':<8}{'received':>10}{'recorded':>10}{'median ms':>11}{'p99 ms':>9}{'max ms':>9}")
    for name in ("body", "cloud"):
        r = results[name]
        print(f"{name:<8}{r['received']:>10}{r['recorded']:>10}{r.get('median_ms', float('nan')):>11.2f}"
              f"{r.get('p99_ms', float('nan')):>9.2f}{r.get('max_ms', float('nan')):>9.2f}")
    if proc.returncode != 0:
        print(log[-2000:])
    emit_json(results, a.json)
    return 0 if proc.returncode == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
