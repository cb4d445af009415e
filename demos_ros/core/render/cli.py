"""Render a scene with a motion to PNG frames and an MP4.

    python -m demos_ros.core.render --scene-seed 3 --out /tmp/render            # new scene + motion
    python -m demos_ros.core.render --dataset DIR --sample 12 --out /tmp/render # a dataset sample

From ``--scene-seed`` the scene is generated (``--kind``), scanned, and one
motion is made in it by ``--motions`` (the motion generator, or kinematic
test walks with ``synthetic``).  From ``--dataset`` the stored scene cloud
and the stored motion of sample ``--sample`` of ``--split`` are drawn: the
sample's window (current frame + 60 future frames), or the whole motion with
``--whole-motion``.  Frames go to ``OUT/frame_XXXX.png``, the video to
``OUT/motion.mp4`` (when ffmpeg is available, via imageio-ffmpeg).

:func:`main` is the entry point: it reads the config files (``--config``,
default the shipped ``config/*.yaml``) once, builds the body model (and the
motion generator) and hands them to :func:`run_render` as a :class:`RenderSetup`.
"""
from __future__ import annotations

import argparse
import logging
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from demos_ros.core.constants import FPS
from demos_ros.core import rotations
from demos_ros.core.body.model import BodyModel
from demos_ros.core.config import ConfigError
from demos_ros.core.dataset.cli import generator_for
from demos_ros.core.dataset.config import DatasetConfig
from demos_ros.core.dataset.generate import MOTION_SOURCES, configure_process, make_motion_source
from demos_ros.core.dataset.reader import DatasetReader
from demos_ros.core.perception.cloud import voxel_downsample
from demos_ros.core.procedural.generator import MotionGenerator
from demos_ros.core.render.draw import FrameRenderer, View, body_geometry, frame_indices
from demos_ros.core.world.config import WorldConfig
from demos_ros.core.world.layout import generate_scene
from demos_ros.core.world.scan import sample_scan

log = logging.getLogger("demos_ros.render")


@dataclass(frozen=True)
class RenderSetup:
    """What :func:`run_render` draws with, built from the config files by :func:`main`."""

    ds_cfg: DatasetConfig                  # cloud voxel, fps and motion settings of --scene-seed
    world_cfg: WorldConfig                 # scene and scan of --scene-seed
    body: BodyModel                        # poses the drawn body
    generator: Optional[MotionGenerator] = None   # motions of --scene-seed with --motions generator


def load_render_setup(a: argparse.Namespace) -> RenderSetup:
    """The :class:`RenderSetup` of the parsed command ``a``, from its config files ``a.config``
    (None: the shipped ones); the generator only where ``--scene-seed`` needs one."""
    generator = generator_for(a.motions, a.config) if a.scene_seed is not None else None
    body = generator.model if generator is not None else BodyModel.from_config(a.config)
    return RenderSetup(DatasetConfig.from_config(a.config), WorldConfig.from_config(a.config), body, generator)


def add_render_arguments(ap: argparse.ArgumentParser) -> None:
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--scene-seed", type=int, help="generate this scene and a motion in it")
    src.add_argument("--dataset", type=Path, help="render a sample of this dataset directory")
    ap.add_argument("--out", type=Path, required=True, help="output directory for PNGs and the MP4")
    ap.add_argument("--kind", default="room", choices=("room", "hall", "street"), help="scene kind (--scene-seed)")
    ap.add_argument("--motions", choices=MOTION_SOURCES, default="generator",
                    help="motion source for --scene-seed")
    ap.add_argument("--motion-index", type=int, default=0, help="which generated motion of the scene")
    ap.add_argument("--sample", type=int, default=0, help="sample index (--dataset)")
    ap.add_argument("--split", default="train", choices=("train", "test"))
    ap.add_argument("--whole-motion", action="store_true", help="draw the sample's whole motion")
    ap.add_argument("--every", type=int, default=3, help="draw every n-th frame")
    ap.add_argument("--max-frames", type=int, default=60, help="at most this many PNG frames")
    ap.add_argument("--width", type=int, default=960)
    ap.add_argument("--height", type=int, default=540)
    ap.add_argument("--no-video", action="store_true", help="PNG frames only")
    ap.add_argument("--skeleton", action="store_true", help="draw the skeleton over the body mesh")
    ap.add_argument("--png-colors", type=int, default=0,
                    help="write palette PNGs with this many colours (e.g. 128: ~3x smaller files); 0 = RGB")
    ap.add_argument("--config", type=Path, nargs="*", default=None, help="YAML files (default: config/*.yaml)")


def write_mp4(path: Path, frames: list[np.ndarray], fps: float) -> Optional[Path]:
    """Write RGB frames (H, W, 3) uint8 to an H.264 MP4; None when ffmpeg is unavailable."""
    try:
        import imageio_ffmpeg
    except ImportError:
        log.warning("imageio-ffmpeg is not installed: no MP4 written (pip install imageio-ffmpeg)")
        return None
    H, W, _ = frames[0].shape
    w = imageio_ffmpeg.write_frames(str(path), (W, H), fps=fps, codec="libx264", pix_fmt_out="yuv420p",
                                    macro_block_size=2, quality=6, ffmpeg_log_level="error")
    w.send(None)
    for f in frames:
        w.send(np.ascontiguousarray(f))
    w.close()
    return path


def write_png(path: Path, img: np.ndarray, colors: int = 0) -> Path:
    """Write an RGB image (H, W, 3) uint8 as PNG; ``colors`` > 0 quantises it to a palette."""
    from PIL import Image

    im = Image.fromarray(img)
    if colors > 0:
        im = im.quantize(colors=min(256, colors), method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
    im.save(path, optimize=True)
    return path


def motion_from_scene_seed(a: argparse.Namespace, setup: RenderSetup):
    """(scene points (N, 3), motion dict, title, first frame) for ``--scene-seed``."""
    ds_cfg, world_cfg = setup.ds_cfg, setup.world_cfg
    scene = generate_scene(a.scene_seed, a.kind, world_cfg)
    points = voxel_downsample(sample_scan(scene, world_cfg.scan, seed=a.scene_seed).points, ds_cfg.cloud_voxel)
    source = make_motion_source(a.motions, world_cfg, ds_cfg, setup.generator)
    rng = np.random.default_rng(np.random.SeedSequence([a.scene_seed, 0, 7]))
    recs = source.motions(scene, a.motion_index + 1, rng)
    if len(recs) <= a.motion_index:
        raise RuntimeError(f"the {a.motions} motion source made {len(recs)} motions in {scene.scene_id}")
    rec = recs[a.motion_index]
    motion = {"t": rec.t, "r6": rec.r6, "betas": rec.betas, "body_pose": rec.body_pose,
              "hand_pca": rec.hand_pca, "state": rec.state, "phase": rec.phase}
    return points, motion, f"{scene.scene_id} ({rec.kind})", 0


def motion_from_dataset(a: argparse.Namespace):
    """(scene points, motion dict, title, first frame) for ``--dataset``."""
    r = DatasetReader(a.dataset)
    rows = r.split_index(a.split)
    if not 0 <= a.sample < len(rows):
        raise IndexError(f"--sample {a.sample} out of range: {a.split} has {len(rows)} samples")
    shard, row = (int(v) for v in rows[a.sample])
    sh = r.shards[shard]
    m = int(sh["sample_motion"][row])
    rec = r.motion(shard, m)
    start = int(sh["sample_start"][row])
    scene = r.motion_scene(shard, m)
    if not a.whole_motion:
        rec = rec.cut(start, start + r.horizon + 1)
    motion = {"t": rec.t, "r6": rec.r6, "betas": rec.betas, "body_pose": rec.body_pose,
              "hand_pca": rec.hand_pca, "state": rec.state, "phase": rec.phase}
    title = f"{r.scenes[scene]['id']} {a.split} sample {a.sample}"
    return np.asarray(r.scene_cloud(scene)), motion, title, (0 if a.whole_motion else start)


def run_render(a: argparse.Namespace, setup: RenderSetup) -> int:
    """Draw the frames (and the MP4) the parsed command ``a`` asks for; 0 on success, 2 when
    no motion can be had."""
    configure_process()
    try:
        if a.dataset is not None:
            points, motion, title, first = motion_from_dataset(a)
        else:
            points, motion, title, first = motion_from_scene_seed(a, setup)
    except Exception as exc:  # noqa: BLE001 - report any source problem as a CLI error
        log.error("cannot get a motion to render: %s", exc)
        return 2
    T = len(motion["t"])
    idx = frame_indices(T, a.every, a.max_frames)
    body = setup.body
    sel = np.asarray(idx)
    verts, joints = body_geometry(body, motion["t"][sel], motion["r6"][sel], motion["betas"],
                                  motion["body_pose"][sel], motion["hand_pca"][sel])
    # (T,) body heading (defined while lying too) for the top-down arrow
    yaw = np.asarray(rotations.body_heading(rotations.rot6d_to_matrix(motion["r6"].astype(np.float64))))
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    view = View(width=a.width, height=a.height)
    fr = FrameRenderer(points, motion["t"], view, title, faces=body.faces, skeleton=a.skeleton)
    images = []
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        def tqdm(x, **_):
            return x
    for k, f in enumerate(tqdm(idx, desc="frames", unit="frame")):
        img = fr.draw(f, verts[k], joints[k], float(yaw[f]), int(motion["state"][f]), float(motion["phase"][f]),
                      extra=f"motion frame {first + f}")
        write_png(out / f"frame_{k:04d}.png", img, a.png_colors)
        images.append(img)
    fr.close()
    spacing = float(np.mean(np.diff(idx))) if len(idx) > 1 else 1.0      # frames between drawn frames
    video = None if a.no_video else write_mp4(out / "motion.mp4", images, FPS / spacing)   # real time
    print(f"wrote {len(images)} PNG frames ({a.width}x{a.height}) to {out}" +
          (f" and {video}" if video else ""))
    return 0


def main(argv=None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    ap = argparse.ArgumentParser(prog="python -m demos_ros.core.render", description=__doc__.splitlines()[0])
    add_render_arguments(ap)
    a = ap.parse_args(argv)
    try:
        setup = load_render_setup(a)
    except ConfigError as exc:
        log.error("%s", exc)
        return 2
    return run_render(a, setup)


if __name__ == "__main__":
    sys.exit(main())
