"""The QoS profiles every demos_ros node uses, chosen in one place.

* :func:`sensor_data` — streams a node reads (PointCloud2 scans, body poses):
  BEST_EFFORT, KEEP_LAST with a small depth, VOLATILE.  A late message is
  worth less than the next one, and a best-effort volatile subscription
  matches every publisher, reliable or best-effort, volatile or latched.
* :func:`reliable` — commands, poses and the nodes' outputs (maps, bodies):
  RELIABLE, KEEP_LAST, VOLATILE.  RViz's default subscription (reliable)
  matches it; a reliable subscription does NOT match a best-effort publisher,
  which is why inputs subscribe with :func:`sensor_data`.
* :func:`latched` — state published once or rarely (a static scene, a goal):
  RELIABLE, KEEP_LAST 1, TRANSIENT_LOCAL, so subscribers that join later still
  get the last message.

:func:`incompatible_publisher_events` reports a publisher that cannot match a
subscription (DDS drops its messages without a word otherwise);
:func:`best_effort_input` is the input subscription every node uses: sensor-data
QoS plus a warning, naming the topic and the policy, for such a publisher.  (A
best-effort, volatile subscription with the default deadline and liveliness is
compatible with every publisher's reliability, durability, deadline and
liveliness, so the warning guards against a vendor or a future profile that
is stricter, not against today's publishers.)
"""
from __future__ import annotations

from typing import Callable, Hashable

from rclpy.event_handler import QoSRequestedIncompatibleQoSInfo, SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_policy_name_from_kind

__all__ = ["sensor_data", "reliable", "latched", "incompatible_publisher_events", "best_effort_input"]

#: ``log(level, cause, text)``: a node's throttled logger (:class:`demos_ros.ros.log_throttle.CauseThrottle`)
Log = Callable[[str, Hashable, str], None]


def sensor_data(depth: int = 5) -> QoSProfile:
    """Best-effort, keep-last ``depth`` profile for sensor streams such as clouds."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.VOLATILE,
    )


def reliable(depth: int = 10) -> QoSProfile:
    """Reliable, keep-last ``depth`` profile for commands, poses and outputs."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )


def latched(depth: int = 1) -> QoSProfile:
    """Reliable, transient-local profile: late subscribers get the last ``depth`` messages."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )


def incompatible_publisher_events(report: Callable[[str, int], None]) -> SubscriptionEventCallbacks:
    """Subscription event callbacks calling ``report(policy, count)`` for an incompatible publisher.

    ``policy`` names the last QoS policy that did not match (e.g. "RELIABILITY",
    "DURABILITY"); ``count`` is the number of such publishers seen so far.
    """

    def on_incompatible(info: QoSRequestedIncompatibleQoSInfo) -> None:
        report(qos_policy_name_from_kind(info.last_policy_kind), int(info.total_count))

    return SubscriptionEventCallbacks(incompatible_qos=on_incompatible)


def best_effort_input(node, msg_type, topic: str, callback, log: Log, depth: int = 5):
    """``node``'s :func:`sensor_data` subscription to ``topic`` (matches any publisher) whose
    incompatible-QoS events go to ``log("warning", ("qos", topic, policy), text)``, the text
    naming the resolved topic, the policy and what to change."""

    def report(policy: str, count: int) -> None:
        log("warning", ("qos", topic, policy),
            f"a publisher on '{node.resolve_topic_name(topic)}' offers a QoS incompatible with "
            f"this best-effort subscription (policy {policy}, {count} seen); its messages "
            "are not received: publish with default or sensor-data QoS")

    return node.create_subscription(msg_type, topic, callback, sensor_data(depth),
                                    event_callbacks=incompatible_publisher_events(report))
