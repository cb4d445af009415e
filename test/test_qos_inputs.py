"""Input subscriptions (``qos.best_effort_input``): every publisher is heard, and an
incompatible one is named in a warning with its topic, policy and remedy.

A best-effort, volatile subscription is compatible with every reliability,
durability, deadline and liveliness a publisher can offer, so no real publisher
raises the incompatible-QoS event here: the event handler rclpy registered for
the subscription is called with the event's fields instead.
"""
from __future__ import annotations

import time

import pytest
from geometry_msgs.msg import PoseStamped
from rclpy.qos import DurabilityPolicy, QoSPolicyKind, QoSProfile, ReliabilityPolicy

from demos_ros.ros import qos
from ros_processes import context_node


@pytest.fixture
def node():
    with context_node("qos_inputs_test", "/qos_test") as n:
        yield n


def test_incompatible_publisher_is_named_with_topic_policy_and_remedy(node):
    logged = []
    sub = qos.best_effort_input(node, PoseStamped, "goal_pose", lambda m: None,
                                lambda level, cause, text: logged.append((level, cause, text)))
    assert sub.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
    assert sub.qos_profile.durability == DurabilityPolicy.VOLATILE
    handlers = [h for h in sub.event_handlers if "INCOMPATIBLE_QOS" in str(h.event_type)]
    assert len(handlers) == 1, "one incompatible-QoS handler registered on the subscription"

    class Info:  # the fields of rclpy's QoSRequestedIncompatibleQoSInfo
        last_policy_kind = QoSPolicyKind.DURABILITY
        total_count = 1
        total_count_change = 1

    handlers[0].callback(Info())
    assert len(logged) == 1
    level, cause, text = logged[0]
    assert level == "warning" and cause == ("qos", "goal_pose", "DURABILITY")
    assert "'/qos_test/goal_pose'" in text and "DURABILITY" in text and "sensor-data QoS" in text


@pytest.mark.parametrize("reliability,durability", [
    (ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE),           # RViz's goal tool
    (ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE),        # a sensor driver
    (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL),    # a latched publisher
])
def test_any_publisher_is_heard(node, reliability, durability):
    got, logged = [], []
    qos.best_effort_input(node, PoseStamped, "pose_in", got.append,
                          lambda *a: logged.append(a))
    pub = node.create_publisher(PoseStamped, "pose_in",
                                QoSProfile(depth=5, reliability=reliability, durability=durability))
    msg = PoseStamped()
    msg.pose.orientation.w = 1.0
    deadline = time.monotonic() + 10.0
    while not got and time.monotonic() < deadline:
        pub.publish(msg)
        node.executor_for_test.spin_once(timeout_sec=0.1)
    assert got, f"nothing received from a {reliability.name}/{durability.name} publisher"
    assert logged == []
