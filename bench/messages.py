"""Benchmark of the synthesis node's per-tick messages: rclpy message objects against CDR bytes.

    .venv/bin/python bench/messages.py [--json PATH] [--bodies 1 4 8] [--repeats 200]

What one tick of ``synthesis_node`` publishes, for B bodies of one frame (random poses, the
shipped body model's decimated mesh of ``mesh_triangles`` = 1000 and the latent buffer's 60
frames), each made two ways in the same run, interleaved repeat by repeat:

* **objects** (the baseline): the rclpy message objects (``Marker`` with ``Point`` lists,
  ``Path`` of ``PoseStamped``, ``BodyFrame``, ``Motion`` of 60 ``BodyFrame``) and their
  serialisation (``rclpy.serialization.serialize_message``: the conversion ``publish`` does);
* **bytes**: what the node sends now, written by :mod:`demos_ros.ros.cdr` (``publish`` copies
  the bytes as they are).

Rows: ``markers`` (skeleton, goal and state of every body: every tick), ``markers + mesh``
(with one body's mesh: a mesh tick), ``body`` (the B BodyFrame messages: every tick),
``path`` (B + 1 paths of 60 poses: a path tick), ``motion`` (one body's 60-frame Motion: a motion
tick).  Median ms and the objects / bytes ratio.  Every bytes message is checked to decode
(``deserialize_message``) to the object message first.  A shared 2-core machine: the load
average is printed with the figures.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a source checkout

from _report import emit_json  # noqa: E402
from builtin_interfaces.msg import Time  # noqa: E402
from geometry_msgs.msg import Point, PoseStamped  # noqa: E402
from nav_msgs.msg import Path as PathMsg  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from std_msgs.msg import ColorRGBA, Header  # noqa: E402
from visualization_msgs.msg import Marker, MarkerArray  # noqa: E402

from demos_ros.core.body.model import BodyModel  # noqa: E402
from demos_ros.core.body.skinning import farthest_point_subset  # noqa: E402
from demos_ros.core.constants import AnchorState  # noqa: E402
from demos_ros.core.record import Motion, MotionKind, MotionRecord  # noqa: E402
from demos_ros.core.synthesis.synthesiser import GoalStatus, SynthesisFrame  # noqa: E402
from demos_ros.msg import BodyFrame  # noqa: E402
from demos_ros.msg import Motion as MotionMsg  # noqa: E402
from demos_ros.ros.body_markers import BONES, body_markers, decimate_by_clustering  # noqa: E402
from demos_ros.ros.body_msgs import fields_to_msgs, motion_to_bytes, motion_to_msg  # noqa: E402
from demos_ros.ros.synthesis_msgs import body_frame_fields, body_frame_msgs, path_msg  # noqa: E402

STAMP = Time(sec=1_700_000_000, nanosec=5)


def frame(B: int, rng) -> SynthesisFrame:
    t = rng.normal(size=(B, 3)) + [0.0, 0.0, 0.9]
    return SynthesisFrame(tick=7, stamp=0.0, t=t, r6=np.tile([1.0, 0, 0, 0, 1, 0], (B, 1)),
                          latent=rng.normal(size=(B, 32)), hand=rng.normal(size=(B, 24)) * 0.1,
                          body_pose=rng.normal(size=(B, 21, 3)) * 0.1, betas=np.zeros((B, 10)),
                          joints=t[:, None] + rng.normal(size=(B, 55, 3)) * 0.3, state=np.ones(B, int),
                          phase=np.full(B, 0.1), goal_t=t + 1.0, goal_status=[GoalStatus.ACTIVE] * B,
                          plan_t=t[:, None] + np.cumsum(rng.normal(size=(B, 60, 3)) * 0.02, 1))


# -- the baseline: message objects --------------------------------------------------------
def _marker(ns, i, kind, rgba, points=None) -> Marker:
    m = Marker(header=Header(stamp=STAMP, frame_id="map"), ns=ns, id=i, type=kind, action=Marker.ADD)
    m.pose.orientation.w = 1.0
    m.color = ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
    if points is not None:
        m.points = [Point(x=x, y=y, z=z) for x, y, z in np.asarray(points, np.float64).tolist()]
    return m


def markers_objects(f: SynthesisFrame, ids, mesh, faces, mesh_body) -> MarkerArray:
    out = MarkerArray()
    for b, body_id in enumerate(ids):
        skel = _marker("skeleton", b, Marker.LINE_LIST, (1.0, 0.6, 0.1, 1.0), f.joints[b][BONES.reshape(-1)])
        skel.scale.x = 0.02
        goal = _marker("goal", b, Marker.SPHERE, (0.1, 0.8, 0.2, 0.8))
        goal.pose.position.x, goal.pose.position.y, goal.pose.position.z = (float(v) for v in f.goal_t[b])
        goal.scale.x = goal.scale.y = goal.scale.z = 0.25
        text = _marker("state", b, Marker.TEXT_VIEW_FACING, (1.0, 1.0, 1.0, 1.0))
        text.pose.position.x, text.pose.position.y = float(f.t[b, 0]), float(f.t[b, 1])
        text.pose.position.z = float(f.joints[b, :, 2].max()) + 0.35
        text.scale.z = 0.15
        text.text = f"{body_id}: {AnchorState(int(f.state[b])).name.lower()}, goal active"
        out.markers += [skel, goal, text]
        if mesh is not None and b == mesh_body:
            tri = _marker("mesh", b, Marker.TRIANGLE_LIST, (0.75, 0.7, 0.65, 1.0), mesh[b][faces.reshape(-1)])
            tri.scale.x = tri.scale.y = tri.scale.z = 1.0
            out.markers.append(tri)
    return out


def path_objects(route: np.ndarray) -> PathMsg:
    d = np.diff(route[:, :2], axis=0)
    yaw = np.concatenate([np.arctan2(d[:, 1], d[:, 0]), [0.0]])
    yaw[-1] = yaw[-2]
    path = PathMsg(header=Header(stamp=STAMP, frame_id="map"))
    ns0 = STAMP.sec * 10**9 + STAMP.nanosec
    for k, (p, psi) in enumerate(zip(route.tolist(), yaw.tolist())):
        ps = PoseStamped()
        ps.header.frame_id = "map"
        ns = ns0 + int(round(k / 30.0 * 1e9))
        ps.header.stamp = Time(sec=ns // 10**9, nanosec=ns % 10**9)
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = p
        ps.pose.orientation.z, ps.pose.orientation.w = float(np.sin(psi / 2)), float(np.cos(psi / 2))
        path.poses.append(ps)
    return path


def motion_record(rng) -> Motion:
    T = 60
    rec = MotionRecord(t=rng.normal(size=(T, 3)).astype(np.float32), r6=np.tile([1.0, 0, 0, 0, 1, 0], (T, 1)),
                       betas=np.zeros(10, np.float32), body_pose=rng.normal(size=(T, 21, 3)).astype(np.float32),
                       hand_pca=rng.normal(size=(T, 2, 12)).astype(np.float32),
                       hand_pose=rng.normal(size=(T, 2, 15, 3)).astype(np.float32),
                       body_latent=rng.normal(size=(T, 32)).astype(np.float32), state=np.ones(T, int),
                       phase=rng.random(T).astype(np.float32), omega=np.full(T, 0.03, np.float32), fps=30.0,
                       frame_index=np.arange(T))
    return Motion(frames=rec, goal_t=np.array([1.0, 2.0, 0.9]), goal_r6=np.array([1.0, 0, 0, 0, 1, 0]),
                  goal_state=0, kind=MotionKind.LATENT)


def cases(B: int, bm: BodyModel, faces: np.ndarray, n_mesh: int, rng) -> dict:
    """name -> (objects () -> message, bytes () -> bytes or list of bytes, message type)."""
    f = frame(B, rng)
    ids = [f"demos_{b}" for b in range(B)]
    mesh = rng.normal(size=(B, n_mesh, 3))
    header = Header(stamp=STAMP, frame_id="map")
    omega = np.zeros(B)
    routes = [f.plan_t[0]] + [f.plan_t[b] for b in range(B)]
    motion = motion_record(rng)
    return {
        "markers": (lambda: [markers_objects(f, ids, None, None, None)],
                    lambda: [body_markers(header, f, ids)], MarkerArray),
        "markers + mesh": (lambda: [markers_objects(f, ids, mesh, faces, 0)],
                           lambda: [body_markers(header, f, ids, mesh, faces, (0,))], MarkerArray),
        "body": (lambda: [m for fl, i in zip(body_frame_fields(f, bm, omega, STAMP), ids)
                          for m in fields_to_msgs(fl, "map", i)],
                 lambda: body_frame_msgs(f, bm, omega, STAMP, "map", ids), BodyFrame),
        "path": (lambda: [path_objects(r) for r in routes], lambda: [path_msg(header, r) for r in routes], PathMsg),
        "motion": (lambda: [motion_to_msg(motion, STAMP, "map", "demos_0")],
                   lambda: [motion_to_bytes(motion, STAMP, "map", "demos_0")], MotionMsg),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--bodies", type=int, nargs="+", default=[1, 4, 8])
    ap.add_argument("--repeats", type=int, default=200)
    a = ap.parse_args()
    bm = BodyModel.from_config()
    rest, _ = bm.rest_template()
    keep = farthest_point_subset(bm, 500)                                  # mesh_triangles 1000 (the default)
    faces = decimate_by_clustering(rest, bm.faces, keep)
    rng = np.random.default_rng(0)
    res = {"benchmark": "messages", "mesh_triangles": len(faces), "repeats": a.repeats,
           "load_average_start": os.getloadavg(), "rows": []}
    for B in a.bodies:
        for name, (objects, raw, kind) in cases(B, bm, faces, len(keep), rng).items():
            want = [serialize_message(m) for m in objects()]
            got = raw()
            same = len(want) == len(got) and all(deserialize_message(g, kind) == deserialize_message(w, kind)
                                                 for g, w in zip(got, want))
            t_obj, t_raw = [], []
            for _ in range(a.repeats):                                   # interleaved: load hits both alike
                t = time.perf_counter()
                [serialize_message(m) for m in objects()]
                t_obj.append(time.perf_counter() - t)
                t = time.perf_counter()
                raw()
                t_raw.append(time.perf_counter() - t)
            o, r = float(np.median(t_obj) * 1e3), float(np.median(t_raw) * 1e3)
            res["rows"].append({"bodies": B, "message": name, "objects_ms": o, "bytes_ms": r, "ratio": o / r,
                                "bytes": sum(len(g) for g in got), "decodes_equal": bool(same)})
    res["load_average"] = os.getloadavg()
    print(f"median ms of {a.repeats} repeats; load average {res['load_average_start'][0]:.2f} -> "
          f"{res['load_average'][0]:.2f}")
    print("| bodies | message | objects + serialise (ms) | CDR bytes (ms) | objects / bytes | bytes | decodes equal |")
    print("|---|---|---|---|---|---|---|")
    for r in res["rows"]:
        print(f"| {r['bodies']} | {r['message']} | {r['objects_ms']:.3f} | {r['bytes_ms']:.3f} | {r['ratio']:.1f} "
              f"| {r['bytes']} | {r['decodes_equal']} |")
    emit_json(res, a.json)
    return 0 if all(r["decodes_equal"] for r in res["rows"]) else 1


if __name__ == "__main__":
    sys.exit(main())
