"""The synthesis node's ROS parameters: declared with descriptors and ranges, read, validated.

The shipped values are in ``config/ros/synthesis_node.yaml`` (``ros__parameters``);
:class:`SynthesisSettings` holds one field per parameter with its default.
Parameters marked read-only shape what is built at start-up (networks, bodies,
frames); the others can be changed while the node runs (``ros2 param set``) and
are validated first (:func:`check_change`).  ``transform.<frame>`` parameters
(one per source frame, :mod:`demos_ros.ros.frames`) are found among the given
overrides by :func:`source_frame_names` and declared per frame.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Mapping, Optional, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node

from demos_ros.core.constants import FPS
from demos_ros.core.synthesis.synthesiser import METHODS
from demos_ros.ros.frames import FrameError, FrameMap, parse_transform, valid_frame_name

__all__ = ["SettingsError", "SynthesisSettings", "declare_settings", "source_frame_names", "read_frames",
           "check_change", "start_poses"]

NODE_NAME = "synthesis_node"
TRANSFORM_PREFIX = "transform"


class SettingsError(ValueError):
    """A parameter value the node cannot start with; the message names the parameter."""


@dataclass(frozen=True)
class SynthesisSettings:
    """The node's parameters (described in :data:`DESCRIPTIONS`)."""

    world_frame: str = "map"                          # frame of every output (REP-105 'map')
    rate_hz: float = FPS                              # tick rate, Hz (paper: 30 FPS)
    bodies: tuple[str, ...] = ("demos_0",)            # body ids, one batched synthesiser
    start: tuple[float, ...] = (0.0, 0.0, 0.0)        # x, y, yaw (m, m, rad) on reset; 3 or 3 per body
    body_spacing: float = 1.0                         # m between bodies sharing one start triple
    method: str = "demos"                             # demos | concat | iterative (paper's baselines)
    weights_dir: str = ""                             # networks directory; "" = shipped weights
    synthesis_config: str = ""                        # YAML with 'synthesis' + 'perception'; "" = shipped
    seed: int = 0                                     # seed of z^g, z^p and goal sampling
    torch_threads: int = 1                            # torch CPU threads (1: perception shares the core)
    motion_rate_hz: float = 2.0                       # Motion (S̈_T, 60 frames) per body, Hz; 0 = off
    path_rate_hz: float = 10.0                        # Path of the planned route, Hz; 0 = off
    mesh_rate_hz: float = 2.0                         # mesh TRIANGLE_LIST marker per body (in turn), Hz; 0 = off
    mesh_triangles: int = 1000                        # about this many triangles in the mesh marker
    body_points_rate_hz: float = 5.0                  # body surface PointCloud2, Hz; 0 = off
    body_points_count: int = 800                      # surface points per body
    diagnostics_rate_hz: float = 1.0                  # DiagnosticArray, Hz
    cloud_timeout_s: float = 2.0                      # s: an older cloud is reported stale (still used)
    max_cloud_points: int = 1_000_000                 # larger clouds are thinned by a stride
    ingest_nice: int = 5                              # niceness added to the cloud preparation
    ingest_process: bool = True                       # prepare clouds in a child process (else a thread)
    realtime_priority: int = 0                        # SCHED_FIFO priority of the timer thread; 0 = normal


def _f(lo: float, hi: float) -> list[FloatingPointRange]:
    return [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]


def _i(lo: int, hi: int) -> list[IntegerRange]:
    return [IntegerRange(from_value=lo, to_value=hi, step=1)]


#: name -> (description, read_only, float range, integer range)
DESCRIPTIONS: Mapping[str, tuple] = {
    "world_frame": ("frame of every output and of the synthesis (clouds and goals in other frames need a "
                    "transform.<frame>)", True, None, None),
    "rate_hz": ("tick rate (Hz) of the body stream; each tick executes one 1/30 s frame, so another rate "
                "plays the motion faster or slower", False, _f(1.0, 120.0), None),
    "bodies": ("ids of the synthesised bodies (one batched synthesiser); with several, each has "
               "<id>/goal_pose, <id>/initialpose and <id>/path", True, None, None),
    "start": ("x, y, yaw (m, m, rad) of the bodies on reset: 3 numbers (the bodies lined up body_spacing "
              "apart to the left) or 3 per body", False, None, None),
    "body_spacing": ("m between bodies that share one start triple", False, _f(0.0, 20.0), None),
    "method": (f"synthesis method: one of {list(METHODS)}", True, None, None),
    "weights_dir": ("networks directory (GoalNet, RouteNet, PoseNet, prior); empty = the shipped weights",
                    True, None, None),
    "synthesis_config": ("YAML file with 'synthesis' and 'perception' sections; empty = shipped config/*.yaml",
                         True, None, None),
    "seed": ("seed of z^g, z^p and goal sampling", True, None, _i(0, 2**31 - 1)),
    "torch_threads": ("torch CPU threads (1: perception and the networks share a core)", True, None, _i(1, 64)),
    "motion_rate_hz": ("rate (Hz) of 'motion' (the latent buffer S̈_T, 60 frames); 0 = off", False,
                       _f(0.0, 30.0), None),
    "path_rate_hz": ("rate (Hz) of 'path' (the planned route); 0 = off", False, _f(0.0, 30.0), None),
    "mesh_rate_hz": ("rate (Hz) of each body's mesh TRIANGLE_LIST in 'markers' (the bodies in turn); 0 = off", False, _f(0.0, 30.0), None),
    "mesh_triangles": ("about this many triangles in the decimated mesh marker", True, None, _i(50, 21000)),
    "body_points_rate_hz": ("rate (Hz) of 'body_points' (the body surface cloud); 0 = off", False,
                            _f(0.0, 30.0), None),
    "body_points_count": ("surface points per body in 'body_points'", True, None, _i(10, 10475)),
    "diagnostics_rate_hz": ("rate (Hz) of 'diagnostics'", False, _f(0.1, 10.0), None),
    "cloud_timeout_s": ("a cloud older than this (s) is reported stale in diagnostics (it is still used)",
                        False, _f(0.01, 86400.0), None),
    "max_cloud_points": ("clouds with more points are thinned by a stride before they are prepared", False,
                         None, _i(1000, 100_000_000)),
    "ingest_nice": ("niceness added to the cloud preparation (its process or thread, Linux): on a busy machine "
                    "the ticks win; 0 = the timer's priority", True, None, _i(0, 19)),
    "ingest_process": ("prepare clouds in a child process (off the node's GIL and core); false: in a thread of "
                       "the node", True, None, None),
    "realtime_priority": ("SCHED_FIFO priority (1-99) of the thread that runs the timer, so that other "
                          "processes cannot delay a tick (needs CAP_SYS_NICE or an rtprio limit; else a "
                          "warning and the normal policy); 0 = the normal policy", True, None, _i(0, 99)),
}


def _descriptor(name: str) -> ParameterDescriptor:
    text, read_only, frange, irange = DESCRIPTIONS[name]
    d = ParameterDescriptor(description=text, read_only=read_only)
    if frange is not None:
        d.floating_point_range = frange
    if irange is not None:
        d.integer_range = irange
    return d


def declare_settings(node: Node, defaults: SynthesisSettings = SynthesisSettings(),
                     ignore_override: bool = False) -> SynthesisSettings:
    """Declare every parameter on ``node`` and return their values (checked: :class:`SettingsError`)."""
    values = {}
    for f in fields(SynthesisSettings):
        v = getattr(defaults, f.name)
        param = node.declare_parameter(f.name, list(v) if isinstance(v, tuple) else v, _descriptor(f.name),
                                       ignore_override=ignore_override)
        values[f.name] = tuple(param.value) if isinstance(v, tuple) else param.value
    values["start"] = tuple(float(x) for x in values["start"])
    s = SynthesisSettings(**values)
    problem = _problem(s)
    if problem:
        raise SettingsError(problem)
    return s


def _problem(s: SynthesisSettings) -> str:
    """What is wrong with ``s`` (empty when nothing)."""
    if not valid_frame_name(s.world_frame):
        return f"world_frame '{s.world_frame}': a frame id of letters, digits and '_' (e.g. 'map')"
    if not s.bodies or len(set(s.bodies)) != len(s.bodies) or not all(valid_frame_name(b) for b in s.bodies):
        return (f"bodies {list(s.bodies)}: give distinct ids of letters, digits and '_' (they become topic "
                "namespaces), e.g. ['demos_0', 'demos_1']")
    if s.method not in METHODS:
        return f"method '{s.method}': one of {list(METHODS)}"
    return _start_problem(s.start, len(s.bodies))


def _start_problem(start: Sequence[float], B: int) -> str:
    if len(start) not in (3, 3 * B) or not all(math.isfinite(v) for v in start):
        return f"start {list(start)}: 3 finite numbers x, y, yaw (or 3 per body, {3 * B} for {B} bodies)"
    return ""


def start_poses(start: Sequence[float], B: int, spacing: float) -> list[tuple[float, float, float]]:
    """(x, y, yaw) of B bodies: one triple each, or one shared triple with the bodies lined up to its left."""
    if len(start) == 3 * B:
        return [tuple(start[3 * b:3 * b + 3]) for b in range(B)]
    x, y, yaw = start[:3]
    return [(x - b * spacing * math.sin(yaw), y + b * spacing * math.cos(yaw), yaw) for b in range(B)]


def check_change(params, B: int) -> SetParametersResult:
    """Validate a parameter change of a running node (the ranges are checked by rclpy)."""
    for p in params:
        if p.name == "start":
            problem = _start_problem(list(p.value or []), B)
            if problem:
                return SetParametersResult(successful=False, reason=problem)
        if p.name.startswith(TRANSFORM_PREFIX + "."):
            return SetParametersResult(successful=False, reason=f"{p.name} is read at start-up; restart the node")
    return SetParametersResult(successful=True)


def source_frame_names(args: Optional[Sequence[str]] = None) -> list[str]:
    """The frames given a ``transform.<frame>`` parameter in the node's overrides (command line, params files)."""
    probe = Node(NODE_NAME, start_parameter_services=False, enable_rosout=False,
                 automatically_declare_parameters_from_overrides=True)
    try:
        return sorted(probe.get_parameters_by_prefix(TRANSFORM_PREFIX))
    finally:
        probe.destroy_node()


def read_frames(node: Node, world_frame: str, frames: Sequence[str]) -> FrameMap:
    """Declare ``transform.<frame>`` for each source frame and build the :class:`FrameMap` (:class:`FrameError`)."""
    transforms = {}
    for frame in frames:
        if not valid_frame_name(frame) or frame == world_frame:
            raise FrameError(f"transform.{frame}: a source frame must be a frame id of letters, digits and '_' "
                             f"other than world_frame '{world_frame}'")
        param = node.declare_parameter(f"{TRANSFORM_PREFIX}.{frame}", [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
                                       ParameterDescriptor(description=f"pose of frame '{frame}' in "
                                                           f"'{world_frame}': x, y, z, qx, qy, qz, qw",
                                                           read_only=True))
        transforms[frame] = parse_transform(frame, param.value)
    return FrameMap(world_frame, transforms)
