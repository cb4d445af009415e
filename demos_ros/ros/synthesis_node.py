"""ROS 2 node streaming DEMOS-synthesised SMPL-X bodies at 30 Hz from live or bagged scene clouds.

Subscribes (relative names; every input is best effort, ``qos.sensor_data``, which matches any
publisher, and names a publisher whose QoS cannot match):
  ``cloud``        sensor_msgs/PointCloud2   the scene, any layout; latest wins
  ``goal_pose``    geometry_msgs/PoseStamped a goal (RViz "2D Goal Pose"); x, y and the heading
  ``initialpose``  geometry_msgs/PoseWithCovarianceStamped  places a body (RViz "2D Pose Estimate")
With several ``bodies`` each id has ``<id>/goal_pose`` and ``<id>/initialpose``; the plain
``goal_pose`` and ``initialpose`` address the first body.

Publishes, in ``world_frame`` (reliable QoS), on a timer of ``rate_hz`` on the node's clock
(``use_sim_time`` makes it follow ``/clock``: a bag that ends stops the ticks):
  ``body``         demos_ros/BodyFrame       every tick, one message per body (the execution frame)
  ``motion``       demos_ros/Motion          the latent buffer S̈_T per body, at ``motion_rate_hz`` each
                                             (the bodies in turn, one per tick)
  ``path``         nav_msgs/Path             the first body's planned route (pelvis of S̈_T), at ``path_rate_hz``;
                                             with several bodies also ``<id>/path`` per body
  ``markers``      visualization_msgs/MarkerArray  skeleton LINE_LIST every tick, goal, state text;
                                             the decimated mesh TRIANGLE_LIST at ``mesh_rate_hz`` each
                                             (the bodies in turn, one per tick)
  ``body_points``  sensor_msgs/PointCloud2   the body surfaces, at ``body_points_rate_hz``
  ``diagnostics``  diagnostic_msgs/DiagnosticArray  rate achieved, tick time, cloud age, state, goal status
                                             (keys: :mod:`demos_ros.ros.synthesis_diagnostics`)
At most one of motion, path, mesh and body points goes out per tick (the most overdue), so their
costs spread over the ticks instead of adding up on one.  A tick first publishes the frame the
previous tick computed, stamped with its own start, and then computes the next one: the stream
goes out at the timer's rate whatever a step costs (up to one period), one tick (1 / ``rate_hz``)
behind the synthesis.
Service ``reset`` (std_srvs/Trigger): every body back to ``start``, goals cleared.

Clouds in another frame than ``world_frame`` are moved by a static transform parameter
(``transform.<frame>``; :mod:`demos_ros.ros.frames` says how it maps onto tf2); a cloud or goal
in an unknown frame is reported and skipped.  Clouds are read in a worker thread
(:mod:`demos_ros.ros.cloud_ingest`) and prepared (perception index, elevation graph) in a child
process (:mod:`demos_ros.ros.scene_process`; ``ingest_process: false``: in that thread), so a
300 k-point cloud does not cost a tick; the timer swaps in the newest one before its tick.  Goals are kept per
body (latest wins) and checked on the next tick.

Bad input never stops the stream: a malformed cloud, one in an unknown frame or without finite
points is dropped (the last scene stays, its age is in diagnostics); NaN/inf goals and poses
are ignored, goals inside obstacles or unreachable are refused or re-planned by the
synthesiser (logged, ``REFUSED`` in diagnostics); a tick whose synthesis step fails logs it
and publishes the last frame again.  Logs are throttled per cause.  The synthesiser is built
before the node (``main``: parameters, configs, weights); a missing or corrupt weights file,
a bad config or parameter is one fatal log line naming it and exit status 2.
"""
from __future__ import annotations

import gc
import time
from collections import deque
from typing import Hashable, Optional

import numpy as np
import rclpy
import torch
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import Path
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from demos_ros.core import rotations
from demos_ros.core.body.model import BodyModel, BodyModelError
from demos_ros.core.config import ConfigError
from demos_ros.core.nets.bundle import load_networks
from demos_ros.core.nets.checkpoint import CheckpointError
from demos_ros.core.synthesis.config import SynthesisConfig
from demos_ros.core.synthesis.synthesiser import GoalStatus, SynthesisError, SynthesisFrame, Synthesiser
from demos_ros.msg import BodyFrame as BodyFrameMsg
from demos_ros.msg import Motion as MotionMsg
from demos_ros.ros import qos
from demos_ros.ros.body_markers import BodySurface, body_markers
from demos_ros.ros.body_msgs import PoseMessageError, pose_arrays
from demos_ros.ros.cloud_ingest import CloudIngest, IngestedCloud
from demos_ros.ros.frames import FrameError, FrameMap
from demos_ros.ros.log_throttle import CauseThrottle
from demos_ros.ros.pointcloud2 import create_cloud
from demos_ros.ros.realtime import RealtimeError, policy_text, use_fifo
from demos_ros.ros.scene_process import ScenePreparer
from demos_ros.ros.spinning import fatal_on, run
from demos_ros.ros.synthesis_diagnostics import BodyReport, GcPauses, NodeReport, TickStats, diagnostics_msg
from demos_ros.ros.synthesis_msgs import body_frame_msgs, motion_msg, path_msg, phase_step
from demos_ros.ros.synthesis_settings import (NODE_NAME, SettingsError, SynthesisSettings, check_change,
                                              declare_settings, read_frames, source_frame_names, start_poses)

#: Seconds between two log lines of the same cause.
LOG_THROTTLE_S = 5.0


def _freeze_heap() -> None:
    """Collect, then move every surviving object out of the collector's reach (``gc.freeze``).

    The node's heap after start-up (torch, rclpy, the networks, the body model) is ~230 k
    tracked objects that never die; a full (generation 2) collection walks all of them and
    stopped the timer thread for 0.2-0.35 s every ~7 s (300 k-point clouds at 10 Hz).  Frozen,
    they are skipped: later full collections walk only what was allocated since (< 1 ms).
    """
    gc.collect()
    gc.freeze()


class _Every:
    """An output due once per ``1 / rate`` seconds of the node's clock (rate 0: never)."""

    def __init__(self) -> None:
        self._next = -np.inf

    def lateness(self, now: float, rate: float) -> float:
        """Seconds the output is overdue (>= 0), or -inf when it is not due."""
        if rate > 0 and self._next - now > 1.0 / rate:
            self._next = now                              # the clock went back (a bag played again)
        return -np.inf if rate <= 0 or now < self._next else now - self._next

    def done(self, now: float, rate: float) -> None:
        self._next = max(self._next + 1.0 / rate, now)  # keep the phase; never catch up in bursts


class SynthesisNode(Node):
    """Ingests clouds and goals, ticks the synthesiser, publishes bodies, markers and diagnostics."""

    def __init__(self, synth: Synthesiser, body_model: BodyModel, surface: BodySurface, frames: FrameMap,
                 settings: SynthesisSettings, **node_kwargs) -> None:
        super().__init__(NODE_NAME, **node_kwargs)
        self._settings = declare_settings(self, settings, ignore_override=True)
        read_frames(self, frames.world_frame, frames.source_frames)  # declared for `ros2 param`; read-only
        self._synth, self._body_model, self._surface, self._frames = synth, body_model, surface, frames
        self._ids = list(settings.bodies)
        self._throttle = CauseThrottle(LOG_THROTTLE_S)
        self._refresh_cached_parameters()
        self._frame: Optional[SynthesisFrame] = None      # the newest execution frame: published at the next tick
        self._published: Optional[SynthesisFrame] = None  # the last published frame
        self._phase_prev = np.zeros(len(self._ids))
        self._cloud: Optional[IngestedCloud] = None       # the scene in use
        self._pending_goals: dict[int, tuple[float, float, float]] = {}
        self._pending_starts: dict[int, tuple[float, float, float]] = {}
        self._reset_requested = False
        self._bodies = [BodyReport() for _ in self._ids]
        self._counts = {"step_failures": 0, "goals_received": 0, "goals_ignored": 0}
        self._stats = TickStats(self._rate_hz)
        self._gc = GcPauses()
        self._cloud_to_tick: deque[float] = deque(maxlen=100)  # s from a cloud's stamp to the tick that uses it
        self._every = {k: _Every() for k in ("motion", "path", "mesh", "points", "diagnostics")}
        self._turn = {"motion": -1, "mesh": -1}          # the body whose motion / mesh went out last
        st = self._settings
        self._preparer = ScenePreparer(synth.cfg, st.ingest_nice) if st.ingest_process else None
        self._ingest = CloudIngest(self._preparer or synth.prepare_scene, frames, st.max_cloud_points,
                                   self._report_cloud, nice=0 if st.ingest_process else st.ingest_nice)

        self._cloud_sub = self._input(PointCloud2, "cloud", self._on_cloud)
        self._goal_subs, self._pose_subs = [], []
        for b, body_id in enumerate(self._ids):
            prefixes = [""] if len(self._ids) == 1 else ([f"{body_id}/", ""] if b == 0 else [f"{body_id}/"])
            for pre in prefixes:
                self._goal_subs.append(self._input(PoseStamped, pre + "goal_pose",
                                                   lambda m, b=b: self._on_goal(b, m)))
                self._pose_subs.append(self._input(PoseWithCovarianceStamped, pre + "initialpose",
                                                   lambda m, b=b: self._on_initialpose(b, m)))
        out = qos.reliable()
        self._body_pub = self.create_publisher(BodyFrameMsg, "body", qos.reliable(depth=max(10, 2 * len(self._ids))))
        self._motion_pub = self.create_publisher(MotionMsg, "motion", out)
        self._path_pub = self.create_publisher(Path, "path", out)
        self._body_path_pubs = [self.create_publisher(Path, f"{i}/path", out) for i in self._ids] \
            if len(self._ids) > 1 else []
        self._marker_pub = self.create_publisher(MarkerArray, "markers", out)
        self._points_pub = self.create_publisher(PointCloud2, "body_points", out)
        self._diag_pub = self.create_publisher(DiagnosticArray, "diagnostics", out)
        self._reset_srv = self.create_service(Trigger, "reset", self._on_reset)
        self.add_on_set_parameters_callback(lambda params: check_change(params, len(self._ids)))
        self.add_post_set_parameters_callback(self._apply_parameters)
        self._timer = self.create_timer(1.0 / self._rate_hz, self._on_tick)
        self.get_logger().info(
            f"synthesising {len(self._ids)} bod{'y' if len(self._ids) == 1 else 'ies'} {self._ids} "
            f"({settings.method}, networks '{synth.nets.name}') at {self._rate_hz:g} Hz in '{frames.world_frame}' "
            f"from clouds on '{self._cloud_sub.topic_name}'"
            + (f"; static transforms for {frames.source_frames}" if frames.source_frames else ""))
        try:                                      # last: the threads and the process started above stay normal
            use_fifo(st.realtime_priority)
        except RealtimeError as exc:
            self.get_logger().warning(f"{exc}; the ticks run at the normal policy")
        self._policy = policy_text()
        if st.realtime_priority > 0 and self._policy.startswith("SCHED_FIFO"):
            self.get_logger().info(f"the timer thread runs at {self._policy}")
        _freeze_heap()


    # ------------------------------------------------------------------ plumbing
    def _input(self, msg_type, topic: str, callback):
        """A best-effort input (matches any publisher; clouds: only the latest kept)."""
        return qos.best_effort_input(self, msg_type, topic, callback, self._log,
                                     depth=1 if msg_type is PointCloud2 else 5)

    def _log(self, level: str, cause: Hashable, text: str) -> None:
        """Log ``text`` unless a line of the same ``cause`` went out less than LOG_THROTTLE_S ago."""
        self._throttle.log(self.get_logger(), level, cause, text)

    def _report_cloud(self, cause: Hashable, text: str) -> None:
        level = "info" if cause == ("cloud", "thinned") else "warning"
        self._log(level, cause, f"'{self._cloud_sub.topic_name}': {text}")

    def _refresh_cached_parameters(self) -> None:
        g = lambda name: self.get_parameter(name).value  # noqa: E731
        self._rate_hz = float(g("rate_hz"))
        self._start = [float(v) for v in g("start")]
        self._spacing = float(g("body_spacing"))
        self._rates = {"motion": float(g("motion_rate_hz")), "path": float(g("path_rate_hz")),
                       "mesh": float(g("mesh_rate_hz")), "points": float(g("body_points_rate_hz")),
                       "diagnostics": float(g("diagnostics_rate_hz"))}
        self._cloud_timeout = float(g("cloud_timeout_s"))
        if hasattr(self, "_ingest"):
            self._ingest.max_points = int(g("max_cloud_points"))

    def _apply_parameters(self, params) -> None:
        self._refresh_cached_parameters()
        self._stats.rate_hz = self._rate_hz
        if self._timer.timer_period_ns != round(1e9 / self._rate_hz):
            self._timer.timer_period_ns = round(1e9 / self._rate_hz)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def destroy_node(self) -> None:
        self._gc.close()
        self._ingest.close()
        if self._preparer is not None:
            self._preparer.close()
        super().destroy_node()

    # ------------------------------------------------------------------ inputs
    def _on_cloud(self, msg: PointCloud2) -> None:
        centre = None if self._frame is None else self._frame.t[0]
        if centre is None:
            starts = start_poses(self._start, len(self._ids), self._spacing)
            centre = np.array([starts[0][0], starts[0][1], 0.0])
        self._ingest.submit(msg, self._now(), centre)

    def _pose_in_world(self, kind: str, topic: str, header, pose) -> Optional[tuple[float, float, float]]:
        """(x, y, heading) in the world frame of a pose message, or None (logged) when it cannot be used."""
        try:
            t, R = pose_arrays(pose)
            tf = self._frames.to_world(str(header.frame_id))
            if tf is not None:
                t, R = tf.apply_pose(t, R)
        except (PoseMessageError, FrameError) as exc:
            self._counts["goals_ignored"] += kind == "goal"
            self._log("warning", (kind, type(exc).__name__, topic), f"ignored a {kind} on '{topic}': {exc}")
            return None
        return float(t[0]), float(t[1]), float(rotations.body_heading(R))

    def _on_goal(self, b: int, msg: PoseStamped) -> None:
        self._counts["goals_received"] += 1
        goal = self._pose_in_world("goal", f"{self._ids[b]} goal_pose", msg.header, msg.pose)
        if goal is not None:
            self._pending_goals[b] = goal                  # latest wins; checked on the next tick

    def _on_initialpose(self, b: int, msg: PoseWithCovarianceStamped) -> None:
        start = self._pose_in_world("initial pose", f"{self._ids[b]} initialpose", msg.header, msg.pose.pose)
        if start is not None:
            self._pending_starts[b] = start

    def _on_reset(self, request, response):
        if self._cloud is None:
            response.success, response.message = False, "no scene yet: the bodies start with the first cloud"
            return response
        self._reset_requested = True
        self._pending_goals.clear()
        response.success = True
        response.message = f"{len(self._ids)} bodies restart at {self._start} on the next tick"
        return response

    # ------------------------------------------------------------------ the tick
    def _restart(self, starts, keep_goals: bool) -> None:
        """Reset the synthesiser at ``starts`` in the current scene (the goals re-issued when ``keep_goals``)."""
        goals = []
        if keep_goals and self._frame is not None:
            goals = [(b, tuple(self._frame.goal_t[b, :2])) for b, s in enumerate(self._frame.goal_status)
                     if s == GoalStatus.ACTIVE]
        self._synth.reset(np.asarray(starts, np.float64), self._cloud.points, stamp=self._now())
        self._phase_prev = np.zeros(len(self._ids))
        for b, g in goals:
            self._pending_goals.setdefault(b, g + (float("nan"),))

    def _current_starts(self) -> list[tuple[float, float, float]]:
        f = self._frame
        yaw = rotations.body_heading(rotations.rot6d_to_matrix(np.asarray(f.r6, np.float64)))
        return [(float(f.t[b, 0]), float(f.t[b, 1]), float(yaw[b])) for b in range(len(self._ids))]

    def _prepare_tick(self) -> None:
        """Swap in the newest cloud, apply resets, initial poses and goals (before the step)."""
        fresh = self._ingest.take()
        if fresh is not None:
            first = self._cloud is None
            self._cloud = fresh
            if first:
                self._restart(start_poses(self._start, len(self._ids), self._spacing), keep_goals=False)
                _freeze_heap()                            # the first reset built the bodies' long-lived state
                self._gc.reset()                          # that full collection was ours
                self.get_logger().info(f"first cloud ({fresh.received_points} points, frame "
                                       f"'{fresh.frame_id or self._frames.world_frame}'): bodies placed at "
                                       f"{start_poses(self._start, len(self._ids), self._spacing)}")
            else:
                self._synth.use_scene(fresh.prepared)
            if fresh.stamp > 0:
                self._cloud_to_tick.append(self._now() - fresh.stamp)
        if self._cloud is None:
            return
        if self._reset_requested:
            self._reset_requested = False
            self._restart(start_poses(self._start, len(self._ids), self._spacing), keep_goals=False)
            self._frame = None
            self.get_logger().info("reset: every body back at its start, goals cleared")
        if self._pending_starts:
            starts = self._current_starts() if self._frame is not None else \
                start_poses(self._start, len(self._ids), self._spacing)
            for b, s in self._pending_starts.items():
                starts[b] = s
                self.get_logger().info(f"{self._ids[b]}: placed at x={s[0]:.2f} y={s[1]:.2f} yaw={s[2]:.2f}")
            self._pending_starts.clear()
            self._restart(starts, keep_goals=True)
        if self._pending_goals:
            which = sorted(self._pending_goals)
            goals = [self._pending_goals[b] for b in which]
            self._pending_goals.clear()
            reasons = self._synth.set_goal([(x, y) if not np.isfinite(yaw) else (x, y, yaw) for x, y, yaw in goals],
                                           bodies=which)
            for b, g, why in zip(which, goals, reasons):
                if why:
                    self._bodies[b].goals_refused += 1
                    self._bodies[b].last_event = f"goal ({g[0]:.2f}, {g[1]:.2f}) refused: {why}"
                    self._log("warning", ("goal refused", b), f"{self._ids[b]}: goal ({g[0]:.2f}, {g[1]:.2f}) "
                              f"refused: {why}; the body keeps its previous goal")
                else:
                    self.get_logger().info(f"{self._ids[b]}: goal ({g[0]:.2f}, {g[1]:.2f}) accepted")

    def _step(self) -> Optional[SynthesisFrame]:
        """One synthesis step; on failure (logged) the last frame, which is then published again."""
        try:
            frame = self._synth.step()
        except Exception as exc:  # noqa: BLE001 - the stream must go on whatever one step does
            self._counts["step_failures"] += 1
            self._log("error", ("step", type(exc).__name__),
                      f"synthesis step failed ({type(exc).__name__}: {exc}); publishing the last frame again")
            return self._frame
        for e in frame.events:
            self._event(e)
        return frame

    def _event(self, text: str) -> None:
        """A synthesiser event 'body <b>: ...', logged under the body's id."""
        head, _, rest = text.partition(": ")
        b = int(head.split()[-1]) if head.startswith("body ") and head.split()[-1].isdigit() else None
        if b is None or b >= len(self._ids):
            self.get_logger().info(text)
            return
        self._bodies[b].last_event = rest
        if rest.startswith("goal reached"):
            self._bodies[b].goals_reached += 1
            self.get_logger().info(f"{self._ids[b]}: {rest}")
        else:
            self._log("info", ("event", b, rest.split(" (")[0][:40]), f"{self._ids[b]}: {rest}")

    def _on_tick(self) -> None:
        clock_now, wall = self.get_clock().now(), time.perf_counter()
        start = clock_now.nanoseconds * 1e-9
        if self._frame is not None:               # last tick's frame first: on time, whatever the step costs
            self._publish(self._frame, start, clock_now.to_msg())
        try:
            self._prepare_tick()
        except Exception as exc:  # noqa: BLE001 - a reset or goal that fails must not stop the stream
            self._log("error", ("prepare", type(exc).__name__),
                      f"could not apply the new scene, reset or goals ({type(exc).__name__}: {exc})")
        frame = self._step() if self._cloud is not None else None
        if frame is not None:
            self._frame = frame
        else:
            self._log("info", ("waiting",), f"waiting for a PointCloud2 on '{self._cloud_sub.topic_name}' "
                      f"in '{self._frames.world_frame}'{' or ' + str(self._frames.source_frames) if self._frames.source_frames else ''}")
        if frame is not None:                     # the body stream's ticks (not the ones waiting for a cloud)
            self._stats.add(start, time.perf_counter() - wall)
        if self._every["diagnostics"].lateness(start, self._rates["diagnostics"]) >= 0:
            self._every["diagnostics"].done(start, self._rates["diagnostics"])
            self._publish_diagnostics(start)

    def _publish(self, frame: SynthesisFrame, now: float, stamp) -> None:
        """Every output of ``frame`` that is due at ``now`` (s, node clock), stamped ``stamp``."""
        header = Header(frame_id=self._frames.world_frame, stamp=stamp)
        fresh = frame is not self._published
        self._published = frame
        omega = phase_step(frame.phase, self._phase_prev, frame.state) if fresh else np.zeros(len(self._ids))
        self._phase_prev = np.asarray(frame.phase, np.float64)
        for m in body_frame_msgs(frame, self._body_model, omega, stamp, self._frames.world_frame, self._ids):
            self._body_pub.publish(m)
        extra = self._next_extra(now)            # at most one of the slower outputs per tick: their costs spread
        mesh, mesh_bodies = None, ()
        if extra == "mesh":                      # one body's mesh per tick, in turn (~3.7 k Points each)
            mesh, mesh_bodies = self._surface.mesh(frame), (self._next_body("mesh"),)
        self._marker_pub.publish(body_markers(header, frame, self._ids, mesh, self._surface.mesh_faces, mesh_bodies))
        if extra == "points":
            pts = self._surface.points(frame)                                           # (B, S, 3)
            self._points_pub.publish(create_cloud(header, pts.reshape(-1, 3)))          # (B * S, 3)
        elif extra == "path" and frame.plan_t is not None:
            self._path_pub.publish(path_msg(header, frame.plan_t[0]))
            for b, pub in enumerate(self._body_path_pubs):
                pub.publish(path_msg(header, frame.plan_t[b]))
        elif extra == "motion" and self._synth.latent is not None:
            b = self._next_body("motion")                                         # one body per tick, in turn
            self._motion_pub.publish(motion_msg(self._synth.latent, b, frame.betas[b], frame.goal_t[b],
                                                self._synth.joints_of, self._body_model, stamp,
                                                self._frames.world_frame, self._ids[b], frame.tick))

    def _next_body(self, output: str) -> int:
        """The body whose ``output`` ("motion" or "mesh") goes out now: the bodies in turn."""
        self._turn[output] = (self._turn[output] + 1) % len(self._ids)
        return self._turn[output]

    def _next_extra(self, now: float) -> Optional[str]:
        """The most overdue of motion, path, mesh and body points (marked done), or None."""
        B = len(self._ids)
        rates = dict(self._rates, motion=self._rates["motion"] * B, mesh=self._rates["mesh"] * B)  # one body at a time
        late = {k: self._every[k].lateness(now, rates[k]) for k in ("motion", "path", "mesh", "points")}
        name = max(late, key=late.get)
        if late[name] == -np.inf:
            return None
        self._every[name].done(now, rates[name])
        return name

    def _publish_diagnostics(self, now: float) -> None:
        ing = self._ingest
        counts = {"clouds_received": ing.received, "clouds_superseded": ing.superseded,
                  "clouds_rejected": ing.rejected, "clouds_prepared": ing.prepared, **self._counts}
        extra = self._gc.values() | {"scheduling": self._policy}
        if self._cloud is not None:
            lag = np.asarray(self._cloud_to_tick) * 1e3 if self._cloud_to_tick else np.zeros(1)
            extra |= {"cloud_points": str(self._cloud.prepared.points),
                     "cloud_prepare_ms": f"{self._cloud.prepare_s * 1e3:.1f}", "cloud_frame": self._cloud.frame_id,
                     "cloud_to_tick_ms_p50": f"{np.percentile(lag, 50):.1f}",
                     "cloud_to_tick_ms_p99": f"{np.percentile(lag, 99):.1f}"}
        report = NodeReport(self._stats, None if self._cloud is None else now - self._cloud.received, counts,
                            "" if self._cloud is not None else f"a cloud on '{self._cloud_sub.topic_name}'", extra)
        header = Header(frame_id=self._frames.world_frame, stamp=self.get_clock().now().to_msg())
        self._diag_pub.publish(diagnostics_msg(header, self.get_name(), report, self._frame, self._ids, self._bodies,
                                               self._cloud_timeout))


# ---------------------------------------------------------------------- start-up
def make_node() -> SynthesisNode:
    """Read the parameters, load configs, networks and body model, build the synthesiser, then the node."""
    frames_given = source_frame_names()
    reader = Node(NODE_NAME, start_parameter_services=False, enable_rosout=False)
    try:
        settings = declare_settings(reader)
        frames = read_frames(reader, settings.world_frame, frames_given)
    finally:
        reader.destroy_node()
    torch.set_num_threads(settings.torch_threads)
    torch.set_flush_denormal(True)  # subnormal floats slow the networks' CPU kernels
    paths = [settings.synthesis_config] if settings.synthesis_config else None
    cfg = SynthesisConfig.from_config(paths)
    body_model = BodyModel.from_config()
    nets = load_networks(settings.weights_dir or None)
    synth = Synthesiser(nets, body_model, cfg, method=settings.method, seed=settings.seed)
    surface = BodySurface.build(body_model, synth.joints_of, settings.body_points_count, settings.mesh_triangles)
    return SynthesisNode(synth, body_model, surface, frames, settings)


#: Exit status 2 with one fatal log line for what the node cannot start with.
report_error = fatal_on(NODE_NAME, [
    (CheckpointError, "cannot load the networks: {exc}. Set 'weights_dir' to a networks directory "
                      "(GoalNet, RouteNet, PoseNet, prior) or leave it empty for the shipped weights."),
    ((ConfigError, BodyModelError, SynthesisError), "cannot build the synthesiser: {exc}"),
    ((ParameterException, SettingsError, FrameError), "bad parameter: {exc}")])


def main(args=None) -> None:
    run(make_node, args, on_error=report_error)


if __name__ == "__main__":
    main()
