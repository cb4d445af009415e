"""Network inputs in the heading-aligned body frame at the current frame T, and back.

The networks see everything in the *body frame* of the current body, the frame
the SAP/BEP maps are already in: origin at the current pelvis ``t0``, axes
turned by ``-body_heading(R(r0))`` about world z (x forward along the heading,
y left, z up; pitch and roll of the body stay in its orientation, so a lying
body stays lying).  For a point or a rotation::

    t_body = Rz(-h) (t_world - t0)        R_body = Rz(-h) R_world       h = body_heading(R(r0))

and 6-D rotations (``r6 = [R[:, 0], R[:, 1]]``) turn column by column, so the
map is exact and linear on them.  Two functions hold the convention:

* :func:`network_inputs` converts a DemosDataset batch (the dict of
  :mod:`demos_ros.core.dataset.torch_dataset`, a leading B on every entry;
  keys in :mod:`demos_ros.core.dataset.reader`) into :class:`NetInputs` and
  the :class:`BodyFrame` it used;
* :func:`to_world` maps network outputs (``t̂ (B, ..., 3)``, ``r̂ (B, ..., 6)``:
  a goal, a route) from that body frame back to the world.

Turning and moving the whole sample about world z leaves every
:class:`NetInputs` field unchanged (tested).
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Mapping, Optional

import torch

from demos_ros.core import rotations
from demos_ros.core.body.model import PosePrior
from demos_ros.core.constants import BODY_LATENT_DIM, HAND_PCA_DIM, NUM_BODY_JOINTS

__all__ = ["BodyFrame", "InputError", "NetInputs", "body_frame", "network_inputs", "to_body", "to_world"]


class InputError(KeyError):
    """A batch lacks what the networks need (the message says which key and what to do)."""

    def __str__(self) -> str:
        return str(self.args[0])


@dataclass(frozen=True)
class BodyFrame:
    """The heading-aligned body frame of B bodies at the current frame T."""

    origin: torch.Tensor     # (B, 3) t0, world pelvis position, m
    heading: torch.Tensor    # (B,) h = body_heading(R(r0)), rad

    def rotation(self) -> torch.Tensor:
        """(B, 3, 3) Rz(h): body-frame axes in world coordinates."""
        return rotations.matrix_from_yaw(self.heading)


def body_frame(t0: torch.Tensor, r0: torch.Tensor) -> BodyFrame:
    """The body frame of pelvis ``t0 (B, 3)`` and world orientation ``r0 (B, 6)``."""
    heading = rotations.body_heading(rotations.rot6d_to_matrix(r0.to(torch.float64)))   # (B,)
    return BodyFrame(origin=t0, heading=heading.to(t0.dtype))


def _turn(Rz: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Apply (B, 3, 3) rotations to vectors ``v (B, ..., 3)``."""
    B = v.shape[0]
    flat = v.reshape(B, -1, 3)                                          # (B, N, 3)
    return (flat @ Rz.transpose(1, 2)).reshape(v.shape)


def _turn6(Rz: torch.Tensor, r6: torch.Tensor) -> torch.Tensor:
    """Turn 6-D rotations ``r6 (B, ..., 6)`` column by column: r6 of Rz R."""
    cols = r6.reshape(*r6.shape[:-1], 2, 3)                             # (B, ..., 2, 3) columns of R
    return _turn(Rz, cols).reshape(r6.shape)


def to_body(frame: BodyFrame, t: Optional[torch.Tensor], r6: Optional[torch.Tensor] = None):
    """World ``t (B, ..., 3)`` and ``r6 (B, ..., 6)`` -> body frame (either may be None)."""
    Rt = frame.rotation().transpose(1, 2).to(frame.origin.dtype)        # (B, 3, 3) Rz(-h)
    tb = None
    if t is not None:
        B = t.shape[0]
        shift = frame.origin.reshape(B, *([1] * (t.ndim - 2)), 3)       # (B, 1.., 3)
        tb = _turn(Rt, t - shift)
    return tb, (None if r6 is None else _turn6(Rt, r6))


def to_world(frame: BodyFrame, t: Optional[torch.Tensor], r6: Optional[torch.Tensor] = None):
    """Network outputs in the body frame -> world: ``t (B, ..., 3)`` positions (m) and
    ``r6 (B, ..., 6)`` orientations (6-D, as predicted: not re-orthonormalised).

    The inverse of :func:`to_body`: ``t_world = t0 + Rz(h) t``, ``R_world = Rz(h) R``.
    """
    R = frame.rotation().to(frame.origin.dtype)                         # (B, 3, 3) Rz(h)
    tw = None
    if t is not None:
        B = t.shape[0]
        shift = frame.origin.reshape(B, *([1] * (t.ndim - 2)), 3)
        tw = _turn(R, t) + shift
    return tw, (None if r6 is None else _turn6(R, r6))


@dataclass(frozen=True)
class NetInputs:
    """What GoalNet, RouteNet and PoseNet read, in the body frame (B bodies, K = HORIZON frames).

    ``P = θp ⊕ θh`` is a pose as the networks see it: the 32-d pose-prior latent
    and both hands' 12 PCA coefficients, left then right (START_POSE_DIM = 56).
    Targets (goal, route, pose, states, phases) are None at inference; scene
    parts are None when the batch does not carry them.
    """

    r0: torch.Tensor                          # (B, 6) current root orientation R_0 (its t is the origin)
    betas: torch.Tensor                       # (B, 10) β
    start_pose: torch.Tensor                  # (B, 56) f_sp = P_0 = θp ⊕ θh
    phase0: torch.Tensor                      # (B,) current phase in [0, 1)
    goal_t: Optional[torch.Tensor] = None     # (B, 3) t_g
    goal_r: Optional[torch.Tensor] = None     # (B, 6) r_g
    route_t: Optional[torch.Tensor] = None    # (B, K, 3) t_{1:k}
    route_r: Optional[torch.Tensor] = None    # (B, K, 6) r_{1:k}
    pose: Optional[torch.Tensor] = None       # (B, K, 56) P_{1:k}
    state: Optional[torch.Tensor] = None      # (B, K) int64 anchor states 0..NUM_STATES-1
    phase: Optional[torch.Tensor] = None      # (B, K) phases in [0, 1)
    omega: Optional[torch.Tensor] = None      # (B, K) ω, phase steps, cycles/frame
    sap: Optional[torch.Tensor] = None        # (B, L1, L2) angular depth, m
    sap_mask: Optional[torch.Tensor] = None   # (B, L1, L2) bool, bin holds a point
    bep: Optional[torch.Tensor] = None        # (B, M, M) elevation, m
    bep_mask: Optional[torch.Tensor] = None   # (B, M, M) bool
    points: Optional[torch.Tensor] = None     # (B, N, 3) nearest scene points, nearest first, m
    points_mask: Optional[torch.Tensor] = None  # (B, N) bool, real points

    @property
    def batch_size(self) -> int:
        return self.r0.shape[0]

    def to(self, device) -> "NetInputs":
        """The same inputs on ``device``."""
        return NetInputs(**{f.name: (None if getattr(self, f.name) is None else getattr(self, f.name).to(device))
                            for f in fields(self)})


def _need(batch: Mapping[str, torch.Tensor], key: str, why: str) -> torch.Tensor:
    if key not in batch:
        raise InputError(f"batch has no {key!r}: {why}")
    return batch[key]


def _latents(batch, latent_key: str, pose_key: str, prior: Optional[PosePrior]) -> Optional[torch.Tensor]:
    """θp from the batch, or the prior's encoder mean of the axis-angle pose; None when neither exists."""
    if latent_key in batch:
        return batch[latent_key].float()
    if pose_key not in batch:
        return None
    if prior is None or not hasattr(prior, "encode"):
        raise InputError(f"batch has no {latent_key!r} (the dataset stores no θp latents) and no pose prior "
                         f"was given to encode {pose_key!r}; pass prior=VPoser(...) or generate the dataset "
                         "with prior_checkpoint")
    pose = batch[pose_key].float()
    lead = pose.shape[:-2]
    with torch.no_grad():
        mu = prior.encode(pose.reshape(-1, NUM_BODY_JOINTS, 3)).mean                   # (N, 32)
    return mu.reshape(*lead, BODY_LATENT_DIM)


def network_inputs(batch: Mapping[str, torch.Tensor], prior: Optional[PosePrior] = None,
                   num_points: Optional[int] = None) -> tuple[NetInputs, BodyFrame]:
    """A DemosDataset batch (dict of tensors with a leading B) -> (:class:`NetInputs`, :class:`BodyFrame`).

    Needs ``t0``, ``r0``, ``betas``, ``hand0``, ``phase0`` and ``latent0`` (or
    ``pose0`` plus a ``prior`` whose encoder mean gives θp); everything else is
    optional and converted when present: the goal (``goal_t``, ``goal_r``), the
    future (``route_t``, ``route_r``, ``latent``/``pose``, ``hand``, ``state``,
    ``phase``, ``omega``), the maps (``sap``, ``sap_mask``, ``bep``,
    ``bep_mask``, already body-aligned: passed as they are) and the scene crop
    (``cloud``, ``cloud_mask``: the first ``num_points`` of it, i.e. the
    nearest, turned into the body frame).  Positions and orientations go
    through :func:`to_body`; shapes, dtypes and meanings in :class:`NetInputs`.
    """
    t0 = _need(batch, "t0", "the current pelvis position").float()                 # (B, 3)
    r0w = _need(batch, "r0", "the current root orientation").float()                # (B, 6)
    B = t0.shape[0]
    frame = body_frame(t0, r0w)
    _, r0 = to_body(frame, None, r0w)
    lat0 = _latents(batch, "latent0", "pose0", prior)
    if lat0 is None:
        raise InputError("batch has neither 'latent0' nor 'pose0': the current body pose is needed")
    hand0 = _need(batch, "hand0", "the current hand PCA θh").float().reshape(B, HAND_PCA_DIM)
    start_pose = torch.cat([lat0, hand0], -1)                                       # (B, 56)
    out = dict(r0=r0, betas=_need(batch, "betas", "the body shape β").float(), start_pose=start_pose,
               phase0=_need(batch, "phase0", "the current phase").float())
    if "goal_t" in batch:
        out["goal_t"], out["goal_r"] = to_body(frame, batch["goal_t"].float(), batch["goal_r"].float())
    if "route_t" in batch:
        out["route_t"], out["route_r"] = to_body(frame, batch["route_t"].float(), batch["route_r"].float())
    lat = _latents(batch, "latent", "pose", prior)
    if lat is not None and "hand" in batch:
        K = lat.shape[1]
        out["pose"] = torch.cat([lat, batch["hand"].float().reshape(B, K, HAND_PCA_DIM)], -1)   # (B, K, 56)
    for key in ("state", "phase", "omega"):
        if key in batch:
            out[key] = batch[key].long() if key == "state" else batch[key].float()
    for key in ("sap", "bep"):
        if key in batch:
            out[key] = batch[key].float()
            out[f"{key}_mask"] = batch[f"{key}_mask"].bool() if f"{key}_mask" in batch else \
                torch.ones_like(batch[key], dtype=torch.bool)
    if "cloud" in batch:
        n = batch["cloud"].shape[1] if num_points is None else min(num_points, batch["cloud"].shape[1])
        out["points"], _ = to_body(frame, batch["cloud"][:, :n].float())                # (B, N, 3)
        mask = batch.get("cloud_mask")
        out["points_mask"] = (torch.ones(B, n, dtype=torch.bool) if mask is None else mask[:, :n].bool())
    return NetInputs(**out), frame
