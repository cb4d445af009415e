"""The README's demo command runs headless, records every topic into a readable bag and synthesises
the scenario with the shipped networks."""
import json
import subprocess
import sys
from pathlib import Path

from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

REPO = Path(__file__).resolve().parents[1]


def test_demo_records_scenario_and_perception_topics(tmp_path):
    run = subprocess.run([sys.executable, str(REPO / "tools" / "demo.py"), "--seconds", "5", "--out", str(tmp_path),
                          "--scenario", "forklift_across", "--synthesis-seconds", "1"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    bag = tmp_path / "forklift_across_0"
    store = get_typestore(Stores.ROS2_KILTED)
    seen = {}
    with Reader(bag) as reader:
        for conn, _, raw in reader.messages():
            seen.setdefault(conn.topic, store.deserialize_cdr(raw, conn.msgtype))
    assert set(seen) == {"/demo/cloud", "/demo/body_pose", "/demo/goal_pose", "/demo/perception/bev_elevation",
                         "/demo/perception/bev_points", "/demo/perception/sap_points"}
    grid = seen["/demo/perception/bev_elevation"]
    assert grid.info.width == grid.info.height == 41 and (grid.data >= 0).sum() > 100  # floor seen around the body
    assert seen["/demo/cloud"].width > 10_000
    # then the same scenario synthesised offline with the shipped networks
    summary = json.loads((tmp_path / "forklift_across_0_synthesis" / "summary.json").read_text())
    assert summary["ticks"] == 30 and summary["source"] == "forklift_across"
    assert (tmp_path / "forklift_across_0_synthesis" / "motion.mp4").stat().st_size > 0
