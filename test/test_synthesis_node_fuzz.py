"""Fuzzed input into a running synthesis node: random field tables, truncated data, NaN floods,
a 5 M-point cloud, wrong frames and bursts of bad goals.  The node must not crash and its body
stream must keep coming while it is fed (the tiny network set keeps the ticks cheap).  The 5 M-point
cloud (60 MB) is published, but in the runs here the node never received it (a message of that
size hardly fits the shipped 64 MB shared-memory segment); how the node handles one it does
receive is tested in-process (test_synthesis_node_tick.py)."""
from __future__ import annotations

import array

import numpy as np
import rclpy
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Header

from demos_ros.ros.pointcloud2 import create_cloud

from nets_samples import save_tiny_set
from synthesis_node_driver import STARTUP_S, Observer, namespace, pose, start_node
from synthesis_scenes import furnished_cloud

CLOUD = furnished_cloud()
MIN_IN_2S = 10          # see test_synthesis_node.py: the stream's floor on the shared machine


def random_cloud(rng: np.random.Generator) -> PointCloud2:
    """A PointCloud2 with a random field table and geometry, often inconsistent."""
    n = int(rng.integers(0, 400))
    fields = []
    names = list(rng.permutation(["x", "y", "z", "rgb", "intensity", "ring"]))[: int(rng.integers(0, 7))]
    offset = 0
    for name in names:
        dt = int(rng.integers(0, 10))                       # 0 and 9 are no PointField datatype
        count = int(rng.integers(0, 3))
        fields.append(PointField(name=str(name), offset=max(0, int(offset + rng.integers(-2, 3))), datatype=dt, count=count))
        offset += 4 * max(count, 1)
    step = max(1, offset + int(rng.integers(-4, 5)))
    msg = PointCloud2(header=Header(frame_id="map"), height=int(rng.integers(0, 3)), width=n, fields=fields,
                      is_bigendian=bool(rng.integers(0, 2)), point_step=step,
                      row_step=max(0, step * n + int(rng.integers(-2, 3)) * int(rng.integers(0, 2))))
    nbytes = max(0, msg.row_step * msg.height + int(rng.integers(-8, 9)))
    msg.data = array.array("B", rng.integers(0, 256, nbytes, dtype=np.uint8).tobytes())
    return msg


def test_fuzzed_input_never_stops_the_stream(tmp_path):
    weights = save_tiny_set(tmp_path / "tiny")
    ns = namespace("synthesis_node_fuzz")
    proc = start_node(ns, "-p", f"weights_dir:={weights}", "-p", "start:=[-1.5, 0.0, 0.0]",
                      "-p", "max_cloud_points:=200000")
    rng = np.random.default_rng(0)
    try:
        with rclpy.init():
            obs = Observer(ns)
            cloud = lambda: obs.publish_cloud(CLOUD)  # noqa: E731
            assert obs.spin_until(lambda: len(obs.bodies) > 0, STARTUP_S, proc, every=cloud), proc.log()
            windows = []

            def feed(bad, seconds=2.0):
                """Interleave ``bad()`` with good clouds for ``seconds``; record the BodyFrames of the window."""
                step = [0]

                def every():
                    step[0] += 1
                    bad() if step[0] % 2 else cloud()
                obs.spin_for(seconds, every=every, period=0.05)
                windows.append(obs.bodies_received_in(seconds))

            feed(lambda: obs.cloud_pub.publish(random_cloud(rng)))                         # random field tables
            def cut():
                m = create_cloud(Header(frame_id="map"), CLOUD)
                m.data = m.data[: int(rng.integers(0, len(m.data)))]
                obs.cloud_pub.publish(m)
            feed(cut)                                                                      # truncated data
            nan = CLOUD.copy()
            nan[rng.random(len(nan)) < 0.9] = np.nan
            feed(lambda: obs.publish_cloud(np.full((50_000, 3), np.nan, np.float32)) if rng.random() < 0.5
                 else obs.publish_cloud(nan))                                              # NaN floods
            feed(lambda: obs.publish_cloud(CLOUD, str(rng.choice(["lidar", "odom", "/base_link", "camera"]))))

            def goals():
                for _ in range(50):                                                       # a burst of goals
                    g = pose("map", *rng.choice([np.nan, np.inf, -np.inf, 1e9, 0.5, -2.0], 2))
                    if rng.random() < 0.3:
                        g.pose.orientation.w = g.pose.orientation.z = 0.0                  # no rotation
                    if rng.random() < 0.2:
                        g.header.frame_id = "nowhere"
                    obs.goal_pubs[""].publish(g)
                obs.goal_pubs[""].publish(pose("map", 0.7, 0.0))                           # inside BOX
            feed(goals)
            huge = rng.uniform(-3, 3, (5_000_000, 3)).astype(np.float32)                   # 60 MB
            huge[:, 2] = np.abs(huge[:, 2]) * 0.01
            obs.publish_cloud(huge)
            del huge
            feed(lambda: None, 3.0)
            assert proc.poll() is None, proc.log()
            assert all(w >= MIN_IN_2S for w in windows), (windows, proc.log())
            log = proc.log(200000)
            for expected in ("malformed cloud", "PointCloud2 'data'", "no finite point", "neither the world frame",
                             "ignored a goal"):
                assert expected in log, expected
            obs.close()
    finally:
        code = proc.stop()
    assert code == 0, proc.log()
    assert "Traceback" not in proc.log(200000)
