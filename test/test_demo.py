"""The README's demo command runs headless: synthesis_node walks a body through a dynamic scenario,
every topic goes into a readable bag, and the video and summary come from that bag alone."""
import json
import subprocess
import sys
from pathlib import Path

from rosbags.rosbag2 import Reader

from demos_ros.ros.bag_types import project_typestore

REPO = Path(__file__).resolve().parents[1]


def test_demo_synthesises_records_and_summarises_from_the_bag(tmp_path):
    run = subprocess.run([sys.executable, str(REPO / "tools" / "demo.py"), "--seconds", "4", "--out", str(tmp_path),
                          "--scenario", "forklift_across", "--every", "15", "--max-frames", "4"],
                         capture_output=True, text=True, timeout=420)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    bag = tmp_path / "forklift_across_0"
    store = project_typestore()
    seen = {}
    with Reader(bag) as reader:
        for conn, _, raw in reader.messages():
            seen.setdefault(conn.topic, store.deserialize_cdr(raw, conn.msgtype))
    for topic in ("cloud", "goal_pose", "body", "motion", "path", "markers", "body_points", "diagnostics"):
        assert f"/demo/{topic}" in seen, (topic, sorted(seen))
    body = seen["/demo/body"]
    assert body.body_id == "demos_0" and body.header.frame_id == "map" and len(body.joints) == 55 * 3
    goal = seen["/demo/goal_pose"].pose.position
    assert abs(goal.x) + abs(goal.y) > 0                                   # the scenario's goal reached the node
    summary = json.loads((tmp_path / "forklift_across_0_video" / "summary.json").read_text())
    stream = summary["bodies"]["demos_0"]
    assert stream["frames"] > 30 and stream["rate_hz"] > 10                # a body stream, not a few frames
    assert summary["node"]["tick_ms_p99"] > 0 and "collisions" in summary
    assert summary["video"]["frames"] == 4
    assert (tmp_path / "forklift_across_0_video" / "body.mp4").stat().st_size > 0
    out = run.stdout
    assert "rate achieved" in out and "tick time" in out and "collisions" in out and "goal reached" in out
