"""ROS 2 node that plays a rosbag2 bag (MCAP or sqlite3) with its recorded timing.

    ros2 run demos_ros bag_player --ros-args -p bag:=/data/run1
    ros2 run demos_ros bag_player --ros-args -p bag:=/data/run1 -p rate:=0.5 -p start_offset:=12.0 \\
        -p loop:=true -p topics:="['/cloud']"

The ros2 bag CLI does not install here; this node does what ``ros2 bag play
--clock`` does, reading the bag with rosbags.  Every recorded topic (or those
listed in ``topics``) is published under its recorded name with its recorded
type; messages are forwarded as the CDR bytes stored in the bag (no decoding),
so a 300 k-point cloud costs one copy.  A topic whose type is not importable
here (``<package>.msg.<Type>``) is reported and skipped.

Timing: message k, recorded at bag time b_k, is published at wall time
``t0 + (b_k - b_start) / rate``, where b_start = first message time +
``start_offset``.  With ``clock`` true, ``/clock`` (rosgraph_msgs/Clock)
carries the bag time at ``clock_hz`` and with every message, so nodes run with
``use_sim_time:=true`` follow the bag.  Publishers are reliable keep-last 10
(transient local for topics recorded only from latched publishers), which
best-effort and reliable subscribers both receive.

When the bag ends the player logs it and exits with status 0, or, with
``loop``, starts again from ``start_offset`` (the clock jumps back).  ``delay`` waits before the first
message so that subscribers started with the player connect in time, and
``wait_for_subscribers`` then waits until every played topic has one.  A
missing or unreadable bag, or a ``topics`` filter that matches nothing, is a
fatal log line naming it and exit status 2.
"""
from __future__ import annotations

import importlib
import time
from dataclasses import dataclass, fields
from pathlib import Path

import rclpy
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy._rclpy_pybind11 import RCLError
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rosbags.interfaces import QosDurability
from rosbags.rosbag2 import Reader
from rosgraph_msgs.msg import Clock

from demos_ros.ros import qos
from demos_ros.ros.spinning import construct, destroy, fatal_on

NODE_NAME = "bag_player"
#: Seconds the player waits, after the last message, for reliable subscribers to acknowledge it.
ACK_TIMEOUT_S = 2.0
_NSEC = 1_000_000_000
# s: after a publisher has matched its subscriptions, the subscriptions' side of the match may
# still be under way; messages sent then arrive only with a later reliable repair, out of time
MATCH_SETTLE_S = 0.25


class BagError(Exception):
    """A bag that cannot be played (missing, unreadable, no topic to play)."""


@dataclass(frozen=True)
class PlayerSettings:
    """The node's parameters (described in :func:`declare_parameters`)."""
    bag: str = ""
    rate: float = 1.0
    start_offset: float = 0.0
    loop: bool = False
    topics: tuple[str, ...] = ()
    clock: bool = True
    clock_hz: float = 100.0
    delay: float = 0.0
    wait_for_subscribers: bool = False


@dataclass(frozen=True)
class BagTopic:
    """One recorded topic to play."""
    name: str                  # recorded topic name, published as it is
    msgtype: str               # e.g. "sensor_msgs/msg/PointCloud2"
    msg_class: type            # the rclpy message class of msgtype
    profile: QoSProfile        # publisher QoS
    count: int                 # messages recorded


def message_class(msgtype: str) -> type | None:
    """The rclpy class of ``"<package>/msg/<Type>"``; None when it is not importable here."""
    package, kind, name = (msgtype.split("/") + ["", ""])[:3]
    try:
        return getattr(importlib.import_module(f"{package}.{kind}"), name)
    except (ImportError, AttributeError, ValueError):
        return None


def open_bag(path: str | Path) -> Reader:
    """An open rosbags Reader of ``path``: a bag directory (MCAP or sqlite3, told by its metadata.yaml)
    or a single ``.mcap`` / ``.db3`` file.

    Raises :class:`BagError` naming the path when it is missing or unreadable.
    """
    path = Path(path)
    if not str(path) or path == Path("."):
        raise BagError("no bag given: set the 'bag' parameter to a rosbag2 directory (with metadata.yaml)")
    if not path.exists():
        raise BagError(f"'{path}': no such bag")
    try:
        reader = Reader(path)
        reader.open()
    except Exception as exc:  # noqa: BLE001 - rosbags raises several kinds for a bad bag; report them alike
        raise BagError(f"'{path}': cannot be read as a rosbag2 bag ({type(exc).__name__}: {exc})") from exc
    return reader


def bag_topics(reader: Reader, wanted: tuple[str, ...], warn) -> list[BagTopic]:
    """The recorded topics to play: those in ``wanted`` (all when empty) whose type is importable.

    ``warn(text)`` is told about each skipped topic.  Raises :class:`BagError`
    when no topic is left to play.
    """
    out = []
    for name, info in sorted(reader.topics.items()):
        if wanted and name not in wanted:
            continue
        cls = message_class(info.msgtype or "")
        if cls is None:
            warn(f"topic '{name}' of type '{info.msgtype}' skipped: its message package is not importable here")
            continue
        offered = [q for c in info.connections for q in getattr(c.ext, "offered_qos_profiles", [])]
        latched = bool(offered) and all(q.durability == QosDurability.TRANSIENT_LOCAL for q in offered)
        out.append(BagTopic(name, info.msgtype, cls, qos.latched() if latched else qos.reliable(depth=10),
                            info.msgcount))
    missing = [t for t in wanted if t not in reader.topics]
    if missing:
        warn(f"topics {missing} are not in the bag (it has {sorted(reader.topics)})")
    if not out:
        raise BagError(f"'{reader.path}': nothing to play (topics in the bag: {sorted(reader.topics)}, "
                       f"filter: {list(wanted) or 'none'})")
    return out


def declare_parameters(node: Node, settings: PlayerSettings, *, ignore_override: bool = False) -> PlayerSettings:
    """Declare the player's parameters on ``node``; the settings they hold (overrides win)."""
    def rng(lo: float, hi: float) -> list[FloatingPointRange]:
        return [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]

    descriptors = {
        "bag": ParameterDescriptor(description="rosbag2 directory (MCAP or sqlite3)", read_only=True),
        "rate": ParameterDescriptor(description="playback speed factor (2 = twice as fast)", read_only=True,
                                    floating_point_range=rng(0.01, 100.0)),
        "start_offset": ParameterDescriptor(description="seconds into the bag to start from", read_only=True,
                                            floating_point_range=rng(0.0, 1e6)),
        "loop": ParameterDescriptor(description="start again from start_offset when the bag ends", read_only=True),
        "topics": ParameterDescriptor(description="recorded topics to play; empty = all", read_only=True),
        "clock": ParameterDescriptor(description="publish /clock (rosgraph_msgs/Clock) with the bag time",
                                     read_only=True),
        "clock_hz": ParameterDescriptor(description="rate (Hz) of /clock between messages", read_only=True,
                                        floating_point_range=rng(1.0, 1000.0)),
        "delay": ParameterDescriptor(description="seconds to wait before playing (lets subscribers connect)",
                                     read_only=True, floating_point_range=rng(0.0, 3600.0)),
        "wait_for_subscribers": ParameterDescriptor(
            description="after the delay, wait until every played topic has a subscriber", read_only=True),
    }
    values = {}
    for f in fields(PlayerSettings):
        default = getattr(settings, f.name)
        if f.name == "topics":
            param = node.declare_parameter(f.name, list(default) or Parameter.Type.STRING_ARRAY,
                                           descriptors[f.name], ignore_override=ignore_override)
            values[f.name] = tuple(t for t in (param.value or ()) if t)
        else:
            param = node.declare_parameter(f.name, default, descriptors[f.name], ignore_override=ignore_override)
            values[f.name] = param.value
    return PlayerSettings(**values)


def stamp_msg(ns: int):
    """``builtin_interfaces/Time`` of ``ns`` nanoseconds."""
    from builtin_interfaces.msg import Time

    return Time(sec=ns // _NSEC, nanosec=ns % _NSEC)


class BagPlayer(Node):
    """Publishes an open bag's topics with their recorded timing; :meth:`play` runs it.

    ``reader`` is open (:func:`open_bag`) and ``topics`` come from
    :func:`bag_topics`; the node closes the reader when it is destroyed.
    """

    def __init__(self, reader: Reader, topics: list[BagTopic], settings: PlayerSettings, **node_kwargs) -> None:
        super().__init__(NODE_NAME, **node_kwargs)
        declare_parameters(self, settings, ignore_override=True)
        self._reader = reader
        self._settings = settings
        self._pubs = {t.name: self.create_publisher(t.msg_class, t.name, t.profile) for t in topics}
        self._connections = [c for c in reader.connections if c.topic in self._pubs]
        self._clock_pub = self.create_publisher(Clock, "/clock", qos.reliable(depth=1)) if settings.clock else None
        self._first_ns = reader.start_time + int(round(settings.start_offset * _NSEC))
        self.get_logger().info(
            f"'{settings.bag}': {reader.message_count} messages over {reader.duration / _NSEC:.2f} s; playing "
            f"{', '.join(f'{t.name} ({t.msgtype}, {t.count})' for t in topics)} at rate {settings.rate:g} "
            f"from {settings.start_offset:g} s{', looping' if settings.loop else ''}"
            f"{', with /clock' if settings.clock else ''}")

    def play(self, executor: SingleThreadedExecutor) -> int:
        """Play the bag (once, or until shutdown with ``loop``); returns the messages published.

        Between messages ``executor`` serves the node's services and ``/clock`` is sent.
        """
        end = time.monotonic() + self._settings.delay
        while self.context.ok() and time.monotonic() < end:
            executor.spin_once(timeout_sec=max(0.0, end - time.monotonic()))
        if self._settings.wait_for_subscribers:
            self._wait_for_subscribers(executor)
        sent = 0
        while self.context.ok():
            played = self._play_once(executor)
            sent += played
            if not self._settings.loop or played == 0 or not self.context.ok():
                break
            self.get_logger().info(f"bag '{self._settings.bag}' ended: looping from {self._settings.start_offset:g} s")
        if self.context.ok():
            for pub in self._pubs.values():       # the last messages reach reliable subscribers before exit
                pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))
            self.get_logger().info(f"bag '{self._settings.bag}' ended: {sent} messages published")
        return sent

    def _wait_for_subscribers(self, executor: SingleThreadedExecutor) -> None:
        """Serve the executor until every played topic's publisher has matched a subscription."""
        waiting = [p for p in self._pubs.values() if p.get_subscription_count() == 0]
        if waiting:
            self.get_logger().info(f"waiting for subscribers of {[p.topic_name for p in waiting]}")
        while self.context.ok() and any(p.get_subscription_count() == 0 for p in waiting):
            executor.spin_once(timeout_sec=0.05)
        settle = time.monotonic() + MATCH_SETTLE_S
        while waiting and self.context.ok() and time.monotonic() < settle:
            executor.spin_once(timeout_sec=max(0.0, settle - time.monotonic()))

    def _play_once(self, executor: SingleThreadedExecutor) -> int:
        rate = self._settings.rate
        clock_step = _NSEC / self._settings.clock_hz
        t0 = time.monotonic_ns()
        next_clock = t0
        sent = 0

        def bag_now() -> int:
            return self._first_ns + int((time.monotonic_ns() - t0) * rate)

        for conn, stamp, raw in self._reader.messages(connections=self._connections, start=self._first_ns):
            due = t0 + int((stamp - self._first_ns) / rate)          # wall time (ns) of this message
            while True:
                now = time.monotonic_ns()
                if self._clock_pub is not None and now >= next_clock:
                    self._clock_pub.publish(Clock(clock=stamp_msg(min(bag_now(), stamp))))
                    next_clock = now + clock_step
                if now >= due:
                    break
                wake = min(due, next_clock) if self._clock_pub is not None else due
                executor.spin_once(timeout_sec=max(0.0, (wake - now) / _NSEC))
                if not self.context.ok():
                    return sent
            if self._clock_pub is not None:
                self._clock_pub.publish(Clock(clock=stamp_msg(stamp)))
            self._pubs[conn.topic].publish(bytes(raw))
            sent += 1
        return sent

    def destroy_node(self) -> None:
        self._reader.close()
        super().destroy_node()


def read_settings() -> PlayerSettings:
    """The parameters as given on the command line / in parameter files (a short-lived reader node)."""
    reader = Node(NODE_NAME, start_parameter_services=False, enable_rosout=False)
    try:
        return declare_parameters(reader, PlayerSettings())
    finally:
        reader.destroy_node()


def make_node() -> BagPlayer:
    """Read the parameters, open the bag and pick its topics, then build the player."""
    settings = read_settings()
    reader = open_bag(settings.bag)
    try:
        topics = bag_topics(reader, settings.topics, rclpy.logging.get_logger(NODE_NAME).warning)
        return BagPlayer(reader, topics, settings)
    except Exception:
        reader.close()
        raise


#: Exit status 2 with a fatal log line for a bag that cannot be played or a bad parameter.
report_error = fatal_on(NODE_NAME, [(BagError, "cannot play the bag: {exc}"),
                                    (ParameterException, "bad parameter: {exc}")])

def main(args=None) -> None:
    """Play the bag and exit 0 when it ends; a signal stops it (status 0), a bad bag exits 2.

    Like :func:`demos_ros.ros.spinning.run`, except that the node's own
    playback loop, not ``rclpy.spin``, drives the executor.
    """
    try:
        with rclpy.init(args=args):
            try:
                player = construct(make_node)
            except (KeyboardInterrupt, ExternalShutdownException):
                raise
            except Exception as exc:
                status = report_error(exc)
                if status is None:
                    raise
                raise SystemExit(status) from exc
            executor = SingleThreadedExecutor()
            executor.add_node(player)
            try:
                player.play(executor)
            except (RCLError, RuntimeError):
                if player.context.ok():  # not the shutdown race spinning.spin describes (ros2/rclpy#1166)
                    raise
            finally:
                executor.shutdown()
                destroy(player)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


if __name__ == "__main__":
    main()
