"""Upper body of straight procedural walks: trunk counter-rotation, elbow and wrist swing.

For each body shape (beta_1 = beta_0 ... of ``--betas``, all other betas 0) and
walking speed, a body stands, turns onto a straight 8 m path and walks it
(``demos_ros.core.procedural.walk.walk_track``); the body model gives its
joints and :func:`demos_ros.core.eval.upper_body.upper_body_figures` measures
them beside the motion-capture norms (MOTION_FACTS); the head jerk p99 (m/s^3) is the
straight-walk reference for the planned walks of ``bench/world.py``.  Prints a table and a
JSON object (also written to ``--json PATH``).  ``bench/gait.py`` calls
:func:`upper_body_rows` for the same figures.

    .venv/bin/python bench/upper_body.py [--speeds 0.8,1.0,1.3,1.6] [--betas -2,0,2] [--json out.json]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench._report import emit_json  # noqa: E402
from demos_ros.core.body.model import BodyModel  # noqa: E402
from demos_ros.core.body.parts import part_vertex_ids  # noqa: E402
from demos_ros.core.body.sequence import forward_frames  # noqa: E402
from demos_ros.core.eval.travel import head_jerk  # noqa: E402
from demos_ros.core.eval.upper_body import upper_body_figures  # noqa: E402
from demos_ros.core.procedural.config import MotionConfig  # noqa: E402
from demos_ros.core.procedural.generator import RELAXED_HANDS  # noqa: E402
from demos_ros.core.procedural.pose import solve_track, to_smplx_body_pose  # noqa: E402
from demos_ros.core.procedural.skeleton import Skeleton  # noqa: E402
from demos_ros.core.procedural.stand import stand_at  # noqa: E402
from demos_ros.core.procedural.walk import walk_track  # noqa: E402

#: (low, high) norms of MOTION_FACTS / the issue's motion-capture figures
NORMS = {"rotation_correlation": (-1.0, 0.0), "shoulder_rotation_deg": (5.0, 23.0),
         "elbow_range_deg": (12.0, 30.0), "wrist_swing_m": (0.3, 0.45)}


def straight_walk_joints(model: BodyModel, parts: dict, betas: np.ndarray, speed: float,
                         cfg: MotionConfig = MotionConfig(), length: float = 8.0,
                         start_yaw: float = 0.0) -> np.ndarray:
    """World joints (T, 55, 3) of one body walking ``length`` m along +x at ``speed`` m/s."""
    sk = Skeleton.from_model(model, betas, parts)
    stand = stand_at(sk, np.zeros(2), start_yaw, 0.0)
    p0 = stand.pelvis_xy(sk)
    n = int(length / 0.1) + 1
    xy = p0 + np.stack([np.linspace(0.0, length, n), np.zeros(n)], -1)          # (n, 2)
    track, _ = walk_track(sk, cfg, stand, xy, np.zeros(n), speed)
    local, _ = solve_track(track, sk)
    body_pose = to_smplx_body_pose(local)
    hands = np.broadcast_to(RELAXED_HANDS, (len(track), *RELAXED_HANDS.shape)).copy()
    return forward_frames(model, track.t, track.R, sk.betas, body_pose, hands, vertices=False)["joints"]


def upper_body_rows(speeds=(0.8, 1.0, 1.3, 1.6), betas_values=(-2.0, 0.0, 2.0),
                    cfg: MotionConfig = MotionConfig(), model: BodyModel | None = None) -> list[dict]:
    """One row per (beta, speed): the requested speed and beta_0 beside :func:`upper_body_figures`."""
    model = BodyModel.from_config() if model is None else model
    parts = part_vertex_ids(model)
    rows = []
    for b in betas_values:
        betas = np.zeros(model.num_betas)
        betas[0] = b
        for v in speeds:
            j = straight_walk_joints(model, parts, betas, v, cfg)
            rows.append({"beta0": float(b), "speed_requested": float(v), **upper_body_figures(j),
                         "head_jerk_p99": float(np.percentile(head_jerk(j), 99))})
    return rows


def within_norms(rows: list[dict]) -> dict:
    """Per figure of :data:`NORMS`: whether every row is inside it (wrist only at 1.2-1.4 m/s)."""
    out = {}
    for k, (lo, hi) in NORMS.items():
        sel = [r for r in rows if k != "wrist_swing_m" or 1.2 <= r["speed_requested"] <= 1.4]
        out[f"{k} in [{lo}, {hi}]"] = bool(sel) and all(lo <= r[k] <= hi for r in sel)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speeds", default="0.8,1.0,1.3,1.6")
    ap.add_argument("--betas", default="-2,0,2", help="values of beta_0 (other betas 0)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    rows = upper_body_rows([float(v) for v in args.speeds.split(",")],
                           [float(b) for b in args.betas.split(",")])
    print(f"{'beta0':>5s} {'v req':>5s} {'v':>5s} {'corr':>6s} {'pelvis':>7s} {'should':>7s} "
          f"{'elbow':>6s} {'el mean':>7s} {'wrist':>6s} {'jerk99':>6s}")
    for r in rows:
        print(f"{r['beta0']:5.1f} {r['speed_requested']:5.2f} {r['speed']:5.2f} {r['rotation_correlation']:6.2f} "
              f"{r['pelvis_rotation_deg']:6.1f}d {r['shoulder_rotation_deg']:6.1f}d {r['elbow_range_deg']:5.1f}d "
              f"{r['elbow_mean_deg']:6.1f}d {r['wrist_swing_m']:6.3f} {r['head_jerk_p99']:6.0f}")
    print("norms (motion capture): corr < 0, shoulder line 5-23 deg, elbow range 18-28 deg (target >= 12), "
          "wrist 0.3-0.45 m at 1.3 m/s")
    targets = within_norms(rows)
    print("targets:", targets)
    emit_json({"rows": rows, "targets": targets, "norms": NORMS}, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
