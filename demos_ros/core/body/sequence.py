"""Body-model passes over whole sequences (T frames), batched ``chunk`` frames at a time.

:func:`forward_frames` works on plain arrays (any float dtype, the pass runs
in that dtype); :func:`forward_record` runs it over a
:class:`~demos_ros.core.record.MotionRecord`; :func:`with_decoded` returns the
record with the fields a body-model pass adds (decoded hand pose, optionally
world joints), as ``BodyFrame`` messages carry them.
"""
from __future__ import annotations

import dataclasses
from typing import Optional

import numpy as np
import torch

from demos_ros.core.body.model import BodyModel, BodyParams
from demos_ros.core.constants import NUM_JOINTS
from demos_ros.core.record import MotionRecord


def forward_frames(model: BodyModel, t: np.ndarray, r: np.ndarray, betas: np.ndarray, body_pose: np.ndarray,
                   hand_pose: np.ndarray, chunk: int = 120, vertices: bool = True,
                   frames: Optional[np.ndarray] = None) -> dict[str, np.ndarray]:
    """World ``joints (N, 55, 3)`` and ``vertices (N, V, 3)`` of frames ``frames`` (all T when None).

    ``t (T, 3)``, ``r (T, 3, 3) | (T, 6)`` world root orientation, ``betas (num_betas,)``
    shared by all frames, ``body_pose (T, 21, 3)``, ``hand_pose (T, 2, P)`` PCA.
    """
    idx = np.arange(len(t)) if frames is None else np.asarray(frames, dtype=np.int64)   # (N,)
    J, V = [], []
    with torch.no_grad():
        for a in range(0, len(idx), chunk):
            sel = idx[a:a + chunk]
            B = len(sel)
            p = BodyParams(t=t[sel], r=r[sel], betas=np.repeat(np.asarray(betas)[None], B, axis=0),
                           body_pose=body_pose[sel], hand_pose=hand_pose[sel])
            out = model.forward(p)
            J.append(out.joints.numpy())
            if vertices:
                V.append(out.vertices.numpy())
    res = {"joints": np.concatenate(J) if J else np.zeros((0, NUM_JOINTS, 3), np.float32)}
    if vertices:
        res["vertices"] = np.concatenate(V) if V else np.zeros((0, model.num_vertices, 3), np.float32)
    return res


def forward_record(model: BodyModel, rec: MotionRecord, chunk: int = 120, vertices: bool = True,
                   frames: Optional[np.ndarray] = None) -> dict[str, np.ndarray]:
    """:func:`forward_frames` over a record's arrays (the pass runs in float64)."""
    f64 = lambda a: np.asarray(a, np.float64)  # noqa: E731
    return forward_frames(model, f64(rec.t), rec.root_matrix(), f64(rec.betas), f64(rec.body_pose),
                          f64(rec.hand_pca), chunk, vertices, frames)


def with_decoded(model: BodyModel, rec: MotionRecord, joints: bool = False) -> MotionRecord:
    """``rec`` with ``hand_pose (T, 2, 15, 3)`` decoded from θh and, with ``joints``, its world joints."""
    with torch.no_grad():
        hand = model.hand_pca_to_axis_angle(torch.as_tensor(rec.hand_pca, dtype=torch.float64)).numpy()
    extra = {"hand_pose": hand}
    if joints:
        extra["joints"] = forward_record(model, rec, vertices=False)["joints"]
    return dataclasses.replace(rec, **extra)
