"""The synthesis node's tick in-process (no spinning): a failing synthesis step publishes the last
frame again, a goal burst is checked once per tick, and a cloud without a scene yet publishes nothing."""
from __future__ import annotations

import time

import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from std_msgs.msg import Header

from demos_ros.msg import BodyFrame
from demos_ros.ros.pointcloud2 import create_cloud
from demos_ros.ros.synthesis_settings import SynthesisSettings
from synthesis_node_driver import in_process_node, pose
from synthesis_scenes import furnished_cloud


@pytest.fixture(scope="module")
def node():
    with in_process_node(SynthesisSettings(start=(-1.5, 0.0, 0.0), diagnostics_rate_hz=10.0,
                                           ingest_process=False)) as n:
        n.sent = []
        n._body_pub.publish = lambda raw: n.sent.append(deserialize_message(raw, BodyFrame))   # in order
        yield n


def _tick_until_scene(node, timeout=10.0):
    """Tick until the scene is in use and its first frame has gone out (the tick after it is computed)."""
    deadline = time.monotonic() + timeout
    while node._cloud is None and time.monotonic() < deadline:
        node._on_tick()
        time.sleep(0.02)
    node._on_tick()


def test_no_body_before_a_cloud_then_a_failing_step_publishes_the_last_frame(node, monkeypatch):
    node._on_tick()
    assert node.sent == []                                          # no scene yet: nothing to publish
    node._on_cloud(create_cloud(Header(frame_id="map"), furnished_cloud()))
    _tick_until_scene(node)
    assert node.sent, "no body after the first cloud"
    last = node.sent[-1]

    def fail():
        raise RuntimeError("networks blew up")
    monkeypatch.setattr(node._synth, "step", fail)
    before = len(node.sent)
    node._on_tick()
    node._on_tick()
    assert len(node.sent) == before + 2                             # the stream goes on ...
    held = node.sent[-2]                  # the first failing tick publishes the frame computed before it
    assert held.frame_index == last.frame_index + 1
    assert node.sent[-1].frame_index == held.frame_index            # ... then the last frame again
    np.testing.assert_allclose(node.sent[-1].root_pose.position.x, held.root_pose.position.x)
    assert node._counts["step_failures"] == 2
    monkeypatch.undo()
    node._on_tick()                                                 # still the held frame (computed failing)
    node._on_tick()
    assert node.sent[-1].frame_index == held.frame_index + 1       # and synthesis resumes


def test_a_frame_goes_out_at_the_start_of_the_next_tick_stamped_with_it(node, monkeypatch):
    """The stream's stamps and send times follow the timer, not the cost of a step: a tick sends
    the frame computed by the tick before, stamped with its own start, before it steps."""
    _tick_until_scene(node)
    events = []
    real_publish, real_step = node._body_pub.publish, node._synth.step

    def publish(raw):
        msg = deserialize_message(raw, BodyFrame)
        events.append(("publish", msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, msg.frame_index))
        real_publish(raw)

    def step():
        events.append(("step", node.get_clock().now().nanoseconds * 1e-9, None))
        return real_step()
    monkeypatch.setattr(node._body_pub, "publish", publish)
    monkeypatch.setattr(node._synth, "step", step)
    t0 = node.get_clock().now().nanoseconds * 1e-9
    node._on_tick()
    node._on_tick()
    kinds = [e[0] for e in events]
    assert kinds == ["publish", "step", "publish", "step"]
    assert t0 <= events[0][1] <= events[1][1]                       # stamped at the tick's start
    assert events[1][1] <= events[2][1] <= events[3][1]
    assert events[2][2] == events[0][2] + 1                          # the frame the first tick computed


def test_a_burst_of_goals_is_checked_once_on_the_next_tick(node, monkeypatch):
    _tick_until_scene(node)
    calls = []
    real = node._synth.set_goal
    monkeypatch.setattr(node._synth, "set_goal", lambda *a, **k: calls.append(a) or real(*a, **k))
    for x in np.linspace(-2.0, 0.0, 100):
        node._on_goal(0, pose("map", x, -1.0))
    node._on_goal(0, pose("map", float("nan"), 0.0))                # ignored: the last valid one stays
    node._on_tick()
    assert len(calls) == 1 and calls[0][0] == [(0.0, -1.0, 0.0)]


def test_a_5_million_point_cloud_is_thinned_and_prepared_while_the_ticks_go_on(node):
    _tick_until_scene(node)
    node._ingest.max_points = 200_000
    rng = np.random.default_rng(0)
    huge = rng.uniform(-3, 3, (5_000_000, 3)).astype(np.float32)                  # 60 MB
    huge[:, 2] = np.abs(huge[:, 2]) * 0.01                                         # a floor
    prepared = node._ingest.prepared
    node._on_cloud(create_cloud(Header(frame_id="map"), huge))
    del huge
    sent, ticks = len(node.sent), 0
    deadline = time.monotonic() + 60
    while node._ingest.prepared == prepared and time.monotonic() < deadline:
        node._on_tick()                                                            # the timer does not wait
        ticks += 1
        time.sleep(0.005)
    node._on_tick()
    assert node._ingest.prepared == prepared + 1
    assert len(node.sent) - sent == ticks + 1                                      # a body every tick meanwhile
    assert node._cloud.received_points == 5_000_000 and node._cloud.prepared.points <= 200_000
