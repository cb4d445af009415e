"""Command line of offline synthesis.

    python -m demos_ros.core.synthesis --scene person_crossing [--seed 0] --out DIR
    python -m demos_ros.core.synthesis --scene room --seed 3 --out DIR                 # a static procedural room
    python -m demos_ros.core.synthesis --cloud scan.ply|scan.pcd|scan.npy --start X,Y,YAW [--goal X,Y[,YAW]] --out DIR
        [--seconds 20] [--method demos|concat|iterative] [--weights DIR] [--every 2] [--no-video]

``--scene`` is a scenario preset (:mod:`demos_ros.core.world.scenarios`: moving people and
vehicles, its own start and goal) or ``room``/``hall``/``street`` (a static procedural scene
of ``--seed``, start and goal far apart on its floor unless given); ``--cloud`` reads a scan
(open3d reads PLY and PCD; NPY holds an (N, 3) array) in the world frame, z up.  Without
``--goal`` (and for scenes without one) GoalNet samples the goals.  Writes into ``--out``:

    motion.npz      the executed frames as a MotionRecord (t, r6, betas, body_pose, hand_pca, state,
                    phase, omega, body_latent, joints)
    motion.mp4      the body in the scene (every ``--every``-th frame; needs imageio-ffmpeg)
    summary.json    goal reached, time to goal, refused goals, events, per-tick time p50/p99 by part

Numbers that start with a minus sign go after ``=`` (``--start=-1.5,0,0``), as argparse would
read ``-1.5,0,0`` as an option.  A bad file, an unreachable start, or bad weights is one error
line and exit status 2; a refused goal is logged and listed in ``summary.json``.
"""
from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
import torch

from demos_ros.core import rotations
from demos_ros.core.body.model import BodyModel
from demos_ros.core.config import ConfigError
from demos_ros.core.nets.bundle import load_networks
from demos_ros.core.nets.checkpoint import CheckpointError
from demos_ros.core.render.cli import write_mp4
from demos_ros.core.render.draw import FrameRenderer, View, body_geometry, frame_indices
from demos_ros.core.synthesis.config import SynthesisConfig
from demos_ros.core.synthesis.elevation_graph import ElevationGraphError, Unreachable
from demos_ros.core.synthesis.offline import SceneSource, cloud_source, room_source, scenario_source, synthesise
from demos_ros.core.synthesis.synthesiser import METHODS, SynthesisError
from demos_ros.core.world.config import WorldConfig
from demos_ros.core.world.planner import NoPathError
from demos_ros.core.world.scenarios import SCENARIOS, ScenarioError

log = logging.getLogger("demos_ros.synthesis")

STATIC_KINDS = ("room", "hall", "street")


class CloudFileError(ValueError):
    """A cloud file cannot be read; the message names it and says why."""


def read_cloud(path: Path) -> np.ndarray:
    """(N, 3) float32 points of a PLY/PCD (open3d) or NPY file."""
    if not path.is_file():
        raise CloudFileError(f"cloud file {path} does not exist")
    if path.suffix.lower() == ".npy":
        try:
            pts = np.load(path, allow_pickle=False)
        except (ValueError, OSError) as exc:
            raise CloudFileError(f"{path}: not a NumPy array file ({exc})") from exc
    elif path.suffix.lower() in (".ply", ".pcd"):
        import open3d as o3d   # noqa: PLC0415 - heavy optional reader, only for these formats
        pcd = o3d.io.read_point_cloud(str(path))
        pts = np.asarray(pcd.points)
    else:
        raise CloudFileError(f"{path}: unknown cloud format {path.suffix!r}; use .ply, .pcd or .npy")
    pts = np.asarray(pts)
    if pts.ndim != 2 or pts.shape[1] < 3 or len(pts) == 0:
        raise CloudFileError(f"{path}: expected an (N, 3) cloud with N > 0, got shape {pts.shape}")
    pts = pts[:, :3].astype(np.float32)
    keep = np.isfinite(pts).all(1)
    if not keep.any():
        raise CloudFileError(f"{path}: no finite point")
    return pts[keep]


def _floats(text: Optional[str], n: tuple[int, ...], what: str) -> Optional[tuple[float, ...]]:
    if text is None:
        return None
    try:
        v = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise SystemExit(f"--{what}: expected {' or '.join(map(str, n))} comma-separated numbers, got {text!r}")
    if len(v) not in n or not np.isfinite(v).all():
        raise SystemExit(f"--{what}: expected {' or '.join(map(str, n))} finite comma-separated numbers, got {text!r}")
    return v


def make_source(a: argparse.Namespace, body_model: BodyModel, world: WorldConfig, cfg: SynthesisConfig) -> SceneSource:
    start = _floats(a.start, (3,), "start")
    goal = _floats(a.goal, (2, 3), "goal")
    if a.cloud is not None:
        if start is None:
            raise SystemExit("--cloud needs --start X,Y,YAW (where the body stands in the cloud's frame)")
        return cloud_source(read_cloud(a.cloud), start, goal, name=a.cloud.name)
    if a.scene in STATIC_KINDS:
        return room_source(a.seed, world, a.scene, start, goal, cfg.graph)
    src = scenario_source(a.scene, a.seed, world, body_model)
    if start is not None or goal is not None:
        log.warning("--start/--goal are ignored for the scenario preset %s (it has its own)", a.scene)
    return src


def motion_frames(result, source: SceneSource, body_model: BodyModel, every: int, title: Optional[str] = None
                  ) -> tuple[list[np.ndarray], float]:
    """The executed frames drawn (every ``every``-th): the static scene, the body mesh and the
    moving obstacles of ``source`` at each frame's time (red points); -> (RGB images, fps)."""
    rec = result.record
    idx = np.asarray(frame_indices(len(rec.t), every, None))
    verts, joints = body_geometry(body_model, rec.t[idx], rec.r6[idx], rec.betas, rec.body_pose[idx], rec.hand_pca[idx])
    yaw = np.asarray(rotations.body_heading(rotations.rot6d_to_matrix(rec.r6.astype(np.float64))))
    points = source.static_points if source.static_points is not None else source.cloud_at(0.0)
    fr = FrameRenderer(points, rec.t, View(), title or f"{source.name}: {result.summary['method']}",
                       faces=body_model.faces)
    images = []
    try:
        for k, f in enumerate(idx):
            t = float(f) / rec.fps
            moving = [o.points_at(t) for o in source.obstacles if o.is_active(t)]
            arts = []
            if moving:
                m = np.concatenate(moving)
                arts.append(fr.ax.scatter(m[:, 0], m[:, 1], m[:, 2], color="red", s=3.0, linewidths=0, alpha=0.8,
                                          depthshade=False, zorder=2, axlim_clip=True))
                top = m[:: max(1, len(m) // 400)]                                  # the top view: where they are
                arts.append(fr.inset.scatter(top[:, 0], top[:, 1], color="red", s=2.0, linewidths=0, zorder=4))
            images.append(fr.draw(int(f), verts[k], joints[k], float(yaw[f]), int(rec.state[f]), float(rec.phase[f]),
                                  extra=f"tick {int(f)}" + ("   red: moving obstacles" if source.obstacles else "")))
            for art in arts:
                art.remove()
    finally:
        fr.close()
    return images, rec.fps / every


def render_motion(result, source: SceneSource, body_model: BodyModel, out: Path, every: int) -> Optional[Path]:
    """motion.mp4 of the executed frames (:func:`motion_frames`)."""
    images, fps = motion_frames(result, source, body_model, every)
    return write_mp4(out / "motion.mp4", images, fps)


def render_side_by_side(results: dict, source: SceneSource, body_model: BodyModel, path: Path, every: int
                        ) -> Optional[Path]:
    """One MP4 of several methods' motions in the same scene, left to right in the order of
    ``results`` (method -> SynthesisResult), each panel titled with its method; frames at the
    same tick side by side (a shorter motion holds its last frame)."""
    panels = [motion_frames(r, source, body_model, every, f"{source.name}: {m}")[0] for m, r in results.items()]
    n = max(len(p) for p in panels)
    frames = [np.concatenate([p[min(k, len(p) - 1)] for p in panels], axis=1) for k in range(n)]
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_mp4(path, frames, next(iter(results.values())).record.fps / every)


def save_record(path: Path, rec) -> None:
    np.savez_compressed(path, t=rec.t, r6=rec.r6, betas=rec.betas, body_pose=rec.body_pose, hand_pca=rec.hand_pca,
                        state=rec.state, phase=rec.phase, omega=rec.omega, body_latent=rec.body_latent,
                        joints=rec.joints, fps=np.float32(rec.fps))


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m demos_ros.core.synthesis", description=__doc__.splitlines()[0])
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--scene", choices=sorted(SCENARIOS) + list(STATIC_KINDS),
                     help="a scenario preset, or room/hall/street for a static procedural scene of --seed")
    src.add_argument("--cloud", type=Path, help="a scan in the world frame (.ply, .pcd, .npy)")
    ap.add_argument("--seed", type=int, default=0, help="scene seed, and the seed of z^g, z^p and goal sampling")
    ap.add_argument("--start", help="X,Y,YAW of the body (m, m, rad); needed with --cloud")
    ap.add_argument("--goal", help="X,Y[,YAW] goal (default: the scene's, else GoalNet samples)")
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--method", choices=METHODS, default="demos")
    ap.add_argument("--cloud-every", type=int, default=3, help="ticks between scene clouds (dynamic scenes)")
    ap.add_argument("--weights", type=Path, default=None, help="networks directory (default: the shipped weights)")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--every", type=int, default=2, help="draw every n-th frame into the MP4")
    ap.add_argument("--no-video", action="store_true")
    ap.add_argument("--config", type=Path, nargs="*", default=None, help="YAML files (default: config/*.yaml)")
    return ap


def main(argv: Optional[Sequence[str]] = None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    a = build_parser().parse_args(argv)
    torch.set_num_threads(1)
    torch.set_flush_denormal(True)       # subnormal floats slow the networks' CPU kernels
    try:
        cfg = SynthesisConfig.from_config(a.config)
        world = WorldConfig.from_config(a.config)
        body_model = BodyModel.from_config(a.config)
        nets = load_networks(a.weights)
        source = make_source(a, body_model, world, cfg)
        result = synthesise(source, nets, body_model, cfg, a.seconds, a.method, a.seed, a.cloud_every)
    except (CloudFileError, CheckpointError, ConfigError, ScenarioError, NoPathError, Unreachable,
            ElevationGraphError, SynthesisError) as exc:
        log.error("%s", exc)
        return 2
    a.out.mkdir(parents=True, exist_ok=True)
    save_record(a.out / "motion.npz", result.record)
    video = None if a.no_video else render_motion(result, source, body_model, a.out, a.every)
    (a.out / "summary.json").write_text(json.dumps(result.summary, indent=1) + "\n")
    s = result.summary
    print(f"{s['source']} ({s['method']}): {s['ticks']} ticks, goal "
          + (f"reached after {s['time_to_goal_s']:.1f} s" if s["goal_reached"] else "not reached")
          + f", tick p50 {s['tick_ms']['p50']:.1f} ms / p99 {s['tick_ms']['p99']:.1f} ms; wrote {a.out}/motion.npz"
          + (f", {video}" if video else "") + ", summary.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
