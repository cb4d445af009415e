"""Render command: PNG frames of the requested size and an MP4 of a scene with a motion."""
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from demos_ros.core.dataset.config import DatasetConfig
from demos_ros.core.dataset.generate import generate_dataset
from demos_ros.core.render.cli import main as render_main
from demos_ros.core.render.draw import frame_indices

REPO = Path(__file__).resolve().parents[1]
HAVE_FFMPEG = importlib.util.find_spec("imageio_ffmpeg") is not None


def _check_pngs(out: Path, n: int, width: int, height: int) -> list[np.ndarray]:
    pngs = sorted(out.glob("frame_*.png"))
    assert len(pngs) == n
    imgs = [iio.imread(p) for p in pngs]
    for img in imgs:
        assert img.shape[:2] == (height, width)
        assert img.std() > 10                        # not a blank canvas
    return imgs


def test_render_scene_seed_frames_and_mp4(tmp_path):
    out = tmp_path / "r"
    rc = render_main(["--scene-seed", "2", "--motions", "synthetic", "--out", str(out), "--max-frames", "3",
                      "--every", "10", "--width", "480", "--height", "270"])
    assert rc == 0
    imgs = _check_pngs(out, 3, 480, 270)
    assert not np.array_equal(imgs[0], imgs[-1])    # the body moved between frames
    if HAVE_FFMPEG:
        mp4 = out / "motion.mp4"
        assert mp4.is_file() and mp4.stat().st_size > 1000
        assert mp4.read_bytes()[4:8] == b"ftyp"      # an MP4 container


def test_render_dataset_sample_via_module_command(tmp_path):
    ds = tmp_path / "ds"
    generate_dataset(ds, 1, 1, seed=1, workers=1, source="synthetic",
                     cfg=DatasetConfig(motion_seconds=4.0, test_fraction=0.0), progress=False)
    out = tmp_path / "r2"
    env = {**os.environ, "PYTHONPATH": str(REPO), "OMP_NUM_THREADS": "1"}
    p = subprocess.run([sys.executable, "-m", "demos_ros.core.render", "--dataset", str(ds),
                        "--sample", "0", "--out", str(out), "--max-frames", "2", "--every", "30",
                        "--width", "640", "--height", "360", "--no-video"],
                       capture_output=True, text=True, timeout=120, env=env, cwd=REPO)
    assert p.returncode == 0, p.stderr
    _check_pngs(out, 2, 640, 360)
    assert not (out / "motion.mp4").exists()


def test_render_reports_bad_sample(tmp_path):
    ds = tmp_path / "ds"
    generate_dataset(ds, 1, 1, seed=1, workers=1, source="synthetic",
                     cfg=DatasetConfig(motion_seconds=4.0, test_fraction=0.0), progress=False)
    assert render_main(["--dataset", str(ds), "--sample", "100000", "--out", str(tmp_path / "x")]) == 2


@pytest.mark.parametrize("T,every,limit,expected", [(61, 3, 60, 21), (300, 1, 10, 10), (5, 10, None, 1)])
def test_frame_indices(T, every, limit, expected):
    idx = frame_indices(T, every, limit)
    assert len(idx) == expected and idx[0] == 0 and max(idx) < T
    assert list(idx) == sorted(set(idx))
