"""The QoS profiles every demos_ros node uses, chosen in one place.

* :func:`sensor_data` — high-rate sensor streams (PointCloud2 scans):
  BEST_EFFORT, KEEP_LAST with a small depth, VOLATILE.  A late scan is worth
  less than the next one, and a best-effort subscription matches both
  reliable and best-effort publishers.
* :func:`reliable` — commands, poses and the nodes' outputs (maps, bodies):
  RELIABLE, KEEP_LAST, VOLATILE.  RViz's default subscription (reliable)
  matches it; a reliable subscription does NOT match a best-effort publisher.
* :func:`latched` — state published once or rarely (a static scene, a goal):
  RELIABLE, KEEP_LAST 1, TRANSIENT_LOCAL, so subscribers that join later still
  get the last message.
"""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ["sensor_data", "reliable", "latched"]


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
