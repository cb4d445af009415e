"""An MP4 of the synthesised body in its scene, and a summary of the run, from a recorded bag.

    python -m demos_ros.ros.bag_video BAG --out DIR [--body-id demos_0] [--every 2] [--max-frames 300]

The bag (rosbag2, MCAP or sqlite3, e.g. written by rosbags) holds a
``.../body`` topic (demos_ros/msg/BodyFrame, the synthesis node's output) and
a ``.../cloud`` topic (sensor_msgs/PointCloud2, the scene), and optionally
``.../markers`` and ``.../diagnostics`` (diagnostic_msgs/DiagnosticArray).
Topics are found by type and by the last part of their name, so a recording
under a namespace works.

Video (``DIR/body.mp4``): the body of one ``body_id`` (default: the first in
the bag) posed with the body model from its BodyFrames, drawn by
:class:`demos_ros.core.render.draw.FrameRenderer` over the first cloud; points
of the cloud in effect at each drawn frame that are not part of the static
scene (voxels occupied in every sampled cloud) are drawn in red: the moving
people and vehicles.

Summary (``DIR/summary.json``, :func:`summarise`), the synthesis node's last own
report from the diagnostics (``node``: rate achieved, tick time p50/p99, missed
ticks), collisions with moving points (:func:`moving_collisions`), and per body:
``frames``; ``rate_hz`` from the header stamps (the node's tick clock) and
``rate_hz_received`` from the bag's receive times; ``p99_period_ms`` /
``max_period_ms`` of both; ``missed_ticks`` (stamp periods longer than 1.5
nominal periods); and for the bag, ``goal_reached`` events read from the
diagnostics (a key that names the goal whose value turns to one containing
"reached"), ``clouds`` and the message count of every topic.
"""
from __future__ import annotations

import argparse
import json
import logging
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.serialization import deserialize_message
from scipy.spatial import cKDTree
from sensor_msgs.msg import PointCloud2

from demos_ros.core import rotations
from demos_ros.core.body.model import BodyModel
from demos_ros.core.constants import FPS
from demos_ros.core.render.cli import write_mp4
from demos_ros.core.render.draw import FrameRenderer, View, body_geometry, frame_indices
from demos_ros.msg import BodyFrame
from demos_ros.ros.bag_player import BagError, open_bag
from demos_ros.ros.body_msgs import msgs_to_frames
from demos_ros.ros.pointcloud2 import read_points

log = logging.getLogger("demos_ros.bag_video")

BODY_TYPE = "demos_ros/msg/BodyFrame"
CLOUD_TYPE = "sensor_msgs/msg/PointCloud2"
DIAGNOSTICS_TYPE = "diagnostic_msgs/msg/DiagnosticArray"
MISSED_FACTOR = 1.5          # a stamp period longer than this many nominal periods is a missed tick
STATIC_VOXEL = 0.1           # m: voxel size of the static / moving split of the clouds
STATIC_SAMPLES = 8           # clouds sampled to find the static scene
COLLISION_DISTANCE = 0.05    # m: a body vertex this close to a moving scan point is a collision


class BagContentError(BagError):
    """The bag lacks what the video or the summary needs (no BodyFrame topic, unknown body id)."""


@dataclass
class BodyStream:
    """One body's frames in a bag, in bag order."""
    msgs: list = field(default_factory=list)        # BodyFrame messages (rclpy)
    stamps_ns: list = field(default_factory=list)   # header stamps (ns)
    received_ns: list = field(default_factory=list)  # bag receive (log) times (ns)


@dataclass
class BagContents:
    """What :func:`read_bag` found: bodies, when clouds arrived, goal events, topic counts."""
    bodies: dict[str, BodyStream]                   # body_id -> stream, in order of first appearance
    cloud_topic: Optional[str]
    cloud_received_ns: np.ndarray                   # (C,) receive times of the clouds
    goal_events: list[dict]                         # {"t": s from the first body frame, "status", "key", "value"}
    topic_counts: dict[str, int]
    node: dict[str, float] = field(default_factory=dict)  # the synthesis node's last own report (numbers)


def find_topic(topics: dict, msgtype: str, suffix: str) -> Optional[str]:
    """The topic of type ``msgtype`` whose name ends in ``/suffix`` (or the only one of that type)."""
    typed = sorted(name for name, info in topics.items() if info.msgtype == msgtype)
    named = [t for t in typed if t.rsplit("/", 1)[-1] == suffix]
    if named:
        return named[0]
    return typed[0] if len(typed) == 1 else None


def _stamp_ns(header) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def goal_events(diagnostics: list[tuple[int, object]], t0_ns: int) -> list[dict]:
    """Goal-reached events in a time-ordered list of (receive ns, DiagnosticArray).

    An event is a status key naming the goal (``"goal" in key.lower()``)
    whose value comes to contain "reached" (case-insensitive) after not
    containing it (or on its first appearance).
    """
    last: dict[tuple[str, str], bool] = {}
    events = []
    for received, array in diagnostics:
        for status in array.status:
            for kv in status.values:
                if "goal" not in kv.key.lower():
                    continue
                reached = "reached" in kv.value.lower()
                k = (status.name, kv.key)
                if reached and not last.get(k, False):
                    events.append({"t": (received - t0_ns) * 1e-9, "status": status.name, "key": kv.key,
                                   "value": kv.value})
                last[k] = reached
    return events


def read_bag(path: str | Path) -> BagContents:
    """One pass over the bag: every BodyFrame (decoded), cloud receive times, diagnostics' goal events.

    Raises :class:`BagError` for a bag that cannot be read and
    :class:`BagContentError` for one without a BodyFrame topic.
    """
    reader = open_bag(path)
    try:
        topics = reader.topics
        body_topic = find_topic(topics, BODY_TYPE, "body")
        if body_topic is None:
            raise BagContentError(f"'{path}': no {BODY_TYPE} topic to render (topics: {sorted(topics)})")
        cloud_topic = find_topic(topics, CLOUD_TYPE, "cloud")
        diag_topic = find_topic(topics, DIAGNOSTICS_TYPE, "diagnostics")
        wanted = {body_topic, cloud_topic, diag_topic} - {None}
        bodies: dict[str, BodyStream] = {}
        clouds, diagnostics = [], []
        for conn, received, raw in reader.messages(connections=[c for c in reader.connections if c.topic in wanted]):
            if conn.topic == body_topic:
                msg = deserialize_message(raw, BodyFrame)
                stream = bodies.setdefault(msg.body_id, BodyStream())
                stream.msgs.append(msg)
                stream.stamps_ns.append(_stamp_ns(msg.header))
                stream.received_ns.append(received)
            elif conn.topic == cloud_topic:
                clouds.append(received)
            else:
                diagnostics.append((received, deserialize_message(raw, DiagnosticArray)))
        counts = {name: info.msgcount for name, info in sorted(topics.items())}
    finally:
        reader.close()
    if not bodies:
        raise BagContentError(f"'{path}': topic '{body_topic}' holds no BodyFrame message")
    t0 = min(s.received_ns[0] for s in bodies.values())
    return BagContents(bodies, cloud_topic, np.asarray(clouds, np.int64), goal_events(diagnostics, t0), counts,
                       node_report(diagnostics))


def node_report(diagnostics: list[tuple[int, object]], suffix: str = ": synthesis") -> dict[str, float]:
    """The numeric values of the last status named ``<node>: synthesis`` (the synthesis node's own
    report: rate achieved, tick time percentiles, missed ticks, ...; empty when there is none)."""
    for _, array in reversed(diagnostics):
        for status in array.status:
            if status.name.endswith(suffix):
                out = {}
                for kv in status.values:
                    try:
                        out[kv.key] = float(kv.value)
                    except ValueError:
                        continue
                return out
    return {}


def period_stats(times_ns, nominal_hz: float = FPS) -> dict:
    """Rate and period statistics of a stream of times (ns): rate_hz, p99/max period (ms), missed ticks."""
    t = np.asarray(times_ns, np.int64)
    if len(t) < 2:
        return {"rate_hz": None, "p99_period_ms": None, "max_period_ms": None, "missed_ticks": 0}
    dt = np.diff(t) * 1e-6                                            # (T-1,) ms
    span = (t[-1] - t[0]) * 1e-9
    return {
        "rate_hz": float((len(t) - 1) / span) if span > 0 else None,
        "p99_period_ms": float(np.percentile(dt, 99)),
        "max_period_ms": float(dt.max()),
        "missed_ticks": int(np.sum(dt > MISSED_FACTOR * 1e3 / nominal_hz)),
    }


def summarise(contents: BagContents, nominal_hz: float = FPS) -> dict:
    """The run's summary (see the module docstring) as a JSON-ready dict."""
    bodies = {}
    for body_id, s in contents.bodies.items():
        stamped = period_stats(s.stamps_ns, nominal_hz)
        received = period_stats(s.received_ns, nominal_hz)
        bodies[body_id] = {
            "frames": len(s.msgs),
            "duration_s": (s.stamps_ns[-1] - s.stamps_ns[0]) * 1e-9,
            **stamped,
            "rate_hz_received": received["rate_hz"],
            "p99_period_ms_received": received["p99_period_ms"],
            "max_period_ms_received": received["max_period_ms"],
            "states": {int(k): int(v) for k, v in zip(*np.unique([m.state for m in s.msgs], return_counts=True))},
        }
    return {"nominal_hz": nominal_hz, "bodies": bodies, "goal_reached": contents.goal_events,
            "clouds": int(len(contents.cloud_received_ns)), "node": contents.node, "topics": contents.topic_counts}


def voxel_keys(xyz: np.ndarray, voxel: float) -> np.ndarray:
    """(N,) int64 keys of the ``voxel``-sized cells holding the points (N, 3)."""
    ijk = np.floor(xyz / voxel).astype(np.int64) + (1 << 20)          # (N, 3), non-negative for |x| < 100 km
    return (ijk[:, 0] << 42) | (ijk[:, 1] << 21) | ijk[:, 2]


def read_clouds(path: str | Path, topic: str, indices: set[int]) -> dict[int, np.ndarray]:
    """The points (N, 3) of the clouds at positions ``indices`` of ``topic`` (decoded only those)."""
    out = {}
    reader = open_bag(path)
    try:
        conns = [c for c in reader.connections if c.topic == topic]
        for k, (_, _, raw) in enumerate(reader.messages(connections=conns)):
            if k in indices:
                out[k] = read_points(deserialize_message(raw, PointCloud2)).xyz()
            if len(out) == len(indices):
                break
    finally:
        reader.close()
    return out


def _stream_in_scene(contents: BagContents, body_id: Optional[str]) -> tuple[str, BodyStream]:
    """The id and stream of ``body_id`` (None: the first body), in a bag that holds scene clouds."""
    body_id = body_id if body_id is not None else next(iter(contents.bodies))
    if body_id not in contents.bodies:
        raise BagContentError(f"no body '{body_id}' in the bag (bodies: {sorted(contents.bodies)})")
    if contents.cloud_topic is None or len(contents.cloud_received_ns) == 0:
        raise BagContentError("the bag holds no scene cloud (a PointCloud2 topic named .../cloud)")
    return body_id, contents.bodies[body_id]


@dataclass(frozen=True)
class VideoOptions:
    """What :func:`render_video` draws."""
    body_id: Optional[str] = None     # body to draw; None = the first in the bag
    every: int = 1                    # draw every n-th body frame
    max_frames: Optional[int] = 300   # at most this many drawn frames (evenly spread)
    view: View = View()               # picture size and camera


def render_video(path: str | Path, contents: BagContents, out: Path, body_model,
                 options: VideoOptions = VideoOptions()) -> tuple[Optional[Path], int]:
    """Draw the body of ``options.body_id`` in the bag's scene to the MP4 ``out``.

    Returns (the MP4 path, or None without ffmpeg; frames drawn).  Raises
    :class:`BagContentError` for an unknown body id or a bag without clouds.
    """
    body_id, stream = _stream_in_scene(contents, options.body_id)
    rec = msgs_to_frames(stream.msgs)
    idx = frame_indices(len(stream.msgs), options.every, options.max_frames)
    sel = np.asarray(idx)
    cloud_of, clouds, static = _clouds_in_effect(path, contents, np.asarray(stream.received_ns, np.int64)[sel])
    scene = clouds[0][np.isin(voxel_keys(clouds[0], STATIC_VOXEL), static)]
    verts, joints = body_geometry(body_model, rec.t[sel], rec.r6[sel], rec.betas, rec.body_pose[sel],
                                  rec.hand_pca[sel])
    yaw = np.asarray(rotations.body_heading(rotations.rot6d_to_matrix(rec.r6[sel].astype(np.float64))))  # (F,)
    fr = FrameRenderer(scene, rec.t, options.view, f"bag: {body_id}", faces=body_model.faces)
    images = []
    try:
        for k, f in enumerate(idx):
            pts = clouds[int(cloud_of[k])]
            moving = pts[~np.isin(voxel_keys(pts, STATIC_VOXEL), static)]
            moving = moving[moving[:, 2] <= fr.floor_z + options.view.ceiling_cut]
            art = fr.ax.scatter(moving[:, 0], moving[:, 1], moving[:, 2], color="red", s=3.0, linewidths=0,
                                alpha=0.8, depthshade=False, zorder=2, axlim_clip=True)
            images.append(fr.draw(f, verts[k], joints[k], float(yaw[k]), int(rec.state[f]), float(rec.phase[f]),
                                  extra=f"body frame {int(rec.frame_index[f])}   red: moving points"))
            art.remove()
    finally:
        fr.close()
    spacing = float(np.mean(np.diff(idx))) if len(idx) > 1 else 1.0
    out.parent.mkdir(parents=True, exist_ok=True)
    return write_mp4(out, images, FPS / spacing), len(images)


def _clouds_in_effect(path: str | Path, contents: BagContents, received: np.ndarray):
    """For body frames received at ``received (F,)`` ns: the index of the cloud in effect at each (the
    last one received before it, else the first), those clouds (index -> (N, 3)) and the static
    scene's voxel keys (voxels occupied in every one of ``STATIC_SAMPLES`` clouds spread over the bag)."""
    cloud_of = np.maximum(np.searchsorted(contents.cloud_received_ns, received, side="right") - 1, 0)  # (F,)
    samples = np.unique(np.linspace(0, len(contents.cloud_received_ns) - 1, STATIC_SAMPLES).round().astype(int))
    clouds = read_clouds(path, contents.cloud_topic, set(cloud_of.tolist()) | set(samples.tolist()) | {0})
    static = None
    for k in samples:
        keys = np.unique(voxel_keys(clouds[int(k)], STATIC_VOXEL))
        static = keys if static is None else np.intersect1d(static, keys, assume_unique=True)
    return cloud_of, clouds, static


def moving_collisions(path: str | Path, contents: BagContents, body_model, body_id: Optional[str] = None,
                      every: int = 3, distance: float = COLLISION_DISTANCE, vertex_stride: int = 8) -> dict:
    """Frames where the body comes within ``distance`` of a moving point of the cloud it was synthesised in.

    Every ``every``-th body frame is posed with the body model; a frame collides when one of
    its vertices (every ``vertex_stride``-th) is closer than ``distance`` to a point of the
    cloud in effect that is not part of the static scene (the video's red points).  The
    clouds are scans (points a few cm apart on a person or a vehicle), so ``distance`` is wider
    than a vertex-level test against exact surfaces would be.  Returns
    ``{"frames_checked", "collision_frames", "collided", "first_collision_s", "distance_m"}``.
    """
    _, stream = _stream_in_scene(contents, body_id)
    rec = msgs_to_frames(stream.msgs)
    sel = np.arange(0, len(stream.msgs), max(1, int(every)))
    cloud_of, clouds, static = _clouds_in_effect(path, contents, np.asarray(stream.received_ns, np.int64)[sel])
    verts, _ = body_geometry(body_model, rec.t[sel], rec.r6[sel], rec.betas, rec.body_pose[sel], rec.hand_pca[sel])
    moving = {k: c[~np.isin(voxel_keys(c, STATIC_VOXEL), static)] for k, c in clouds.items()}
    hits = np.zeros(len(sel), bool)
    for i in range(len(sel)):                                         # F frames, each a box cut + a kd-tree query
        v = verts[i, ::vertex_stride]                                 # (V', 3)
        p = moving[int(cloud_of[i])]
        near = p[np.all((p >= v.min(0) - distance) & (p <= v.max(0) + distance), axis=1)]
        if len(near):
            hits[i] = cKDTree(near).query(v, distance_upper_bound=distance)[0].min() < distance
    stamps = (np.asarray(stream.stamps_ns, np.int64)[sel] - stream.stamps_ns[0]) * 1e-9
    return {"frames_checked": int(len(sel)), "collision_frames": int(hits.sum()), "collided": bool(hits.any()),
            "first_collision_s": float(stamps[np.argmax(hits)]) if hits.any() else None, "distance_m": distance}


def print_summary(summary: dict, file=None) -> None:
    """A readable table of :func:`summarise`'s dict, on ``file`` (default: standard output)."""
    file = sys.stdout if file is None else file
    print(f"{'body':<12}{'frames':>8}{'rate Hz':>10}{'recv Hz':>10}{'p99 ms':>9}{'max ms':>9}{'missed':>8}", file=file)
    fmt = lambda v, spec: "-" if v is None else format(v, spec)  # noqa: E731
    for body_id, b in summary["bodies"].items():
        print(f"{body_id:<12}{b['frames']:>8}{fmt(b['rate_hz'], '10.3f')}{fmt(b['rate_hz_received'], '10.3f')}"
              f"{fmt(b['p99_period_ms'], '9.2f')}{fmt(b['max_period_ms'], '9.2f')}{b['missed_ticks']:>8}", file=file)
    goals = summary["goal_reached"]
    print(f"goal reached: {len(goals)} time(s)" + "".join(f"\n  t={g['t']:.2f} s {g['status']}: {g['value']}"
                                                        for g in goals), file=file)
    print(f"clouds: {summary['clouds']}", file=file)
    node = summary.get("node") or {}
    if node:
        print(f"node: rate achieved {node.get('rate_hz_achieved', float('nan')):.2f} Hz, tick p50 "
              f"{node.get('tick_ms_p50', float('nan')):.1f} ms, p99 {node.get('tick_ms_p99', float('nan')):.1f} ms, "
              f"missed ticks {int(node.get('missed_ticks', 0))}", file=file)
    c = summary.get("collisions")
    if c:
        print(f"collisions with moving points (< {c['distance_m'] * 100:.0f} cm): {c['collision_frames']} of "
              f"{c['frames_checked']} frames checked" + ("" if c["first_collision_s"] is None else
                                                         f", first at {c['first_collision_s']:.2f} s"), file=file)


def main(argv=None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    ap = argparse.ArgumentParser(prog="python -m demos_ros.ros.bag_video", description=__doc__.splitlines()[0])
    ap.add_argument("bag", type=Path, help="rosbag2 directory (or .mcap / .db3 file)")
    ap.add_argument("--out", type=Path, required=True, help="directory for body.mp4 and summary.json")
    ap.add_argument("--body-id", default=None, help="body to draw (default: the first in the bag)")
    ap.add_argument("--every", type=int, default=1, help="draw every n-th body frame")
    ap.add_argument("--max-frames", type=int, default=300, help="at most this many frames (0: all)")
    ap.add_argument("--width", type=int, default=960)
    ap.add_argument("--height", type=int, default=540)
    ap.add_argument("--no-video", action="store_true", help="the summary only")
    ap.add_argument("--no-collisions", action="store_true", help="skip the collision check against moving points")
    a = ap.parse_args(argv)
    try:
        contents = read_bag(a.bag)
        summary = summarise(contents)
        a.out.mkdir(parents=True, exist_ok=True)
        model = None
        if not a.no_collisions and contents.cloud_topic is not None:
            model = BodyModel.from_config()
            summary["collisions"] = moving_collisions(a.bag, contents, model, a.body_id)
        if not a.no_video:
            options = VideoOptions(a.body_id, a.every, a.max_frames or None, View(width=a.width, height=a.height))
            video, drawn = render_video(a.bag, contents, a.out / "body.mp4", model or BodyModel.from_config(),
                                        options)
            summary["video"] = {"path": None if video is None else str(video), "frames": drawn}
    except BagError as exc:
        log.error("%s", exc)
        return 2
    (a.out / "summary.json").write_text(json.dumps(summary, indent=2))
    print_summary(summary)
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
