"""SMPL-X body layer in the REP-103 world frame, over the ``smplx`` package.

A body is ``M(t, r, beta, theta_p, theta_h)`` (paper section 3.1):

* ``t (B, 3)``: WORLD position of the pelvis (root joint), metres;
* ``r``: WORLD orientation of the pelvis, as 6-D ``(B, 6)`` (first two
  columns of the rotation matrix), axis-angle ``(B, 3)`` or a matrix
  ``(B, 3, 3)``;
* ``betas (B, 10)``: shape;
* body pose: ``(B, 21, 3)`` axis-angle of joints 1..21, or the ``(B, 32)``
  latent ``theta_p`` decoded by a pose prior (any object with
  ``decode(z (B, 32))`` returning ``(B, 21, 3)`` axis-angle or a mapping
  whose ``'pose_body'`` is, e.g. ``demos_ros.core.body.prior.VPoser``);
* hand pose: ``(B, 2, P)`` PCA coefficients (left, right; ``P = 12`` so
  ``theta_h`` has 24 numbers) or ``(B, 2, 15, 3)`` axis-angle.

World mapping
-------------
SMPL-X's canonical body frame has +z forward, +x to the body's left and +y
up.  The world is REP-103 (metres, z up) and a body's own frame is x forward,
y left, z up.  One constant maps the first onto the second::

    R_WORLD_FROM_SMPLX = [[0, 0, 1],
                          [1, 0, 0],
                          [0, 1, 0]]      # smplx z -> world x, x -> y, y -> z

A posed vertex ``v`` of the smplx layer (zero global orientation, zero
translation, pelvis joint ``j0``) lands in the world at::

    x_world = t + R(r) @ R_WORLD_FROM_SMPLX @ (v - j0)

so a rest body with ``r = identity`` faces world +x with its left towards +y,
and ``t`` is exactly the world position of the pelvis joint.  Because SMPL-X
rotates the whole body about ``j0`` this equals feeding the layer the global
orientation ``R_WORLD_FROM_SMPLX^T R(r) R_WORLD_FROM_SMPLX``.
:meth:`BodyModel.rest_pelvis_height` gives the pelvis height above the lowest
rest vertex, so ``t = (x, y, floor + rest_pelvis_height(betas))`` stands a
rest body on a floor.

Model files
-----------
``BodyModelConfig.model_dir`` (``config/body_model.yaml``) names a directory
laid out the way ``smplx`` expects::

    <model_dir>/smplx/SMPLX_NEUTRAL.npz   (or .pkl)
    <model_dir>/smplx/SMPLX_MALE.npz
    <model_dir>/smplx/SMPLX_FEMALE.npz

Put the real SMPL-X files (https://smpl-x.is.tue.mpg.de, licence required)
there and set ``model_dir``; nothing else changes.  An empty ``model_dir``
uses the procedural stand-in (:mod:`demos_ros.core.body.standin`), generated
into the cache on first use.  Both go through the same ``smplx.SMPLX`` code.
"""
from __future__ import annotations

import contextlib
import io
import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Optional, Protocol, Union

import numpy as np
import torch

from demos_ros.core import rotations
from demos_ros.core.config import load_section
from demos_ros.core.constants import BODY_LATENT_DIM

from . import joints as J
from . import standin

log = logging.getLogger(__name__)

ArrayLike = Union[np.ndarray, torch.Tensor]

#: Columns: SMPL-X's x (left), y (up), z (forward) axes in world coordinates.
R_WORLD_FROM_SMPLX = np.array([[0.0, 0.0, 1.0],
                               [1.0, 0.0, 0.0],
                               [0.0, 1.0, 0.0]])



class BodyModelError(ValueError):
    """Bad body parameters or a model directory that cannot be used."""


class PosePrior(Protocol):
    """What the body layer needs from a pose prior (e.g. VPoser)."""

    def decode(self, z: torch.Tensor):
        """(B, 32) latent -> (B, 21, 3) axis-angle, or a mapping with 'pose_body'."""
        ...


@dataclass(frozen=True)
class BodyModelConfig:
    """Section ``body_model`` (``config/body_model.yaml``)."""

    # Directory holding smplx/SMPLX_<GENDER>.npz|pkl; "" = the generated stand-in.
    model_dir: str = ""
    # Which file: neutral, male or female.
    gender: str = "neutral"
    # Shape coefficients beta (the paper uses 10).
    num_betas: int = 10
    # Hand PCA components per hand (the paper's theta_h has 2 x 12 = 24).
    num_hand_pca: int = 12

    def __post_init__(self) -> None:
        if self.gender not in standin.GENDERS:
            raise ValueError(f"gender must be one of {list(standin.GENDERS)}, got {self.gender!r}")
        if not 1 <= self.num_betas <= 300:
            raise ValueError(f"num_betas must be in 1..300, got {self.num_betas}")
        if not 1 <= self.num_hand_pca <= 45:
            raise ValueError(f"num_hand_pca must be in 1..45, got {self.num_hand_pca}")

    @classmethod
    def from_config(cls, paths: Iterable[os.PathLike | str] | None = None, **overrides) -> "BodyModelConfig":
        """Load section ``body_model`` (defaults where the yaml is silent; see :mod:`demos_ros.core.config`)."""
        return load_section(cls, "body_model", paths, overrides)


@dataclass
class BodyParams:
    """Parameters of B bodies; numpy arrays or torch tensors (see module doc)."""

    t: ArrayLike                         # (B, 3) world pelvis position
    r: ArrayLike                         # (B, 6) | (B, 3) | (B, 3, 3) world root orientation
    betas: Optional[ArrayLike] = None    # (B, num_betas); None = zeros
    body_pose: Optional[ArrayLike] = None  # (B, 21, 3) | (B, 63) axis-angle or (B, 32) latent
    hand_pose: Optional[ArrayLike] = None  # (B, 2, P) PCA or (B, 2, 15, 3) axis-angle


@dataclass
class BodyOutput:
    """World-frame result of a forward pass (torch tensors)."""

    joints: torch.Tensor     # (B, 55, 3) SMPL-X joints, world, metres
    vertices: torch.Tensor   # (B, V, 3) mesh vertices, world, metres
    R_root: torch.Tensor     # (B, 3, 3) world root orientation used

    def numpy(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k).detach().cpu().numpy()
                for k in ("joints", "vertices", "R_root")}


def find_model_file(model_dir: os.PathLike | str, gender: str) -> Path:
    """``<model_dir>/smplx/SMPLX_<GENDER>.npz|.pkl`` (or directly in model_dir)."""
    base = Path(model_dir)
    name = f"SMPLX_{gender.upper()}"
    tried = []
    for folder in (base / "smplx", base):
        for ext in ("npz", "pkl"):
            p = folder / f"{name}.{ext}"
            tried.append(str(p))
            if p.is_file():
                return p
    raise BodyModelError(
        f"no SMPL-X model file for gender '{gender}' in {base} (tried {', '.join(tried)}); "
        f"put {name}.npz or .pkl under <model_dir>/smplx/ or leave model_dir empty to use "
        "the generated stand-in model")


def _to_tensor(x: ArrayLike, name: str, dtype=torch.float32) -> torch.Tensor:
    if isinstance(x, torch.Tensor):
        return x.to(dtype)
    try:
        # torch.tensor copies: read-only inputs (memory-mapped datasets) are fine
        return torch.tensor(np.asarray(x, dtype=np.float64), dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise BodyModelError(f"{name}: cannot convert {type(x).__name__} to an array: {exc}")


def _check(x: torch.Tensor, name: str, B: int, tails: tuple[tuple[int, ...], ...]) -> None:
    if x.shape[0] != B or tuple(x.shape[1:]) not in tails:
        want = " or ".join(str((B,) + t) for t in tails)
        raise BodyModelError(f"{name}: expected shape {want}, got {tuple(x.shape)}")


def world_transform(R_root: torch.Tensor) -> torch.Tensor:
    """(B, 3, 3) world root rotation -> (B, 3, 3) ``R(r) @ R_WORLD_FROM_SMPLX``."""
    M = torch.as_tensor(R_WORLD_FROM_SMPLX, dtype=R_root.dtype, device=R_root.device)
    return R_root @ M


def smplx_to_world(x: torch.Tensor, j0: torch.Tensor, R_root: torch.Tensor,
                   t: torch.Tensor) -> torch.Tensor:
    """Map smplx-frame points to the world.

    ``x (B, N, 3)`` smplx layer output, ``j0 (B, 3)`` its pelvis joint,
    ``R_root (B, 3, 3)`` world root orientation, ``t (B, 3)`` world pelvis
    position -> ``(B, N, 3)``: ``t + R_root @ R_WORLD_FROM_SMPLX @ (x - j0)``.
    """
    A = world_transform(R_root)                                   # (B, 3, 3)
    return (x - j0[:, None, :]) @ A.transpose(1, 2) + t[:, None, :]


class BodyModel:
    """Batched SMPL-X forward in the world frame (stand-in or real files).

    Build with :meth:`from_config` (config files), :meth:`build` (a typed
    ``BodyModelConfig``) or give the model file directly.  One
    ``smplx.SMPLX`` layer is created per batch size and kept.
    """

    def __init__(self, model_file: os.PathLike | str, gender: str = "neutral",
                 num_betas: int = 10, num_hand_pca: int = 12,
                 prior: Optional[PosePrior] = None) -> None:
        self.model_file = Path(model_file)
        if not self.model_file.is_file():
            raise BodyModelError(f"model file {self.model_file} does not exist")
        self.gender = gender
        self.num_betas = num_betas
        self.num_hand_pca = num_hand_pca
        self.prior = prior
        self._layers: dict[int, Any] = {}
        self._standin_version = (standin.file_standin_version(self.model_file)
                                 if self.model_file.suffix == ".npz" else None)
        first = self.layer(1)
        n_shape = first.shapedirs.shape[-1]
        if n_shape < num_betas:
            raise BodyModelError(
                f"{self.model_file} has {n_shape} shape directions, fewer than "
                f"num_betas={num_betas}; lower num_betas in config/body_model.yaml")
        comps = np.stack([np.asarray(first.np_left_hand_components, np.float32),
                          np.asarray(first.np_right_hand_components, np.float32)])
        if comps.shape[1] < num_hand_pca:
            raise BodyModelError(
                f"{self.model_file} has {comps.shape[1]} hand components, fewer than "
                f"num_hand_pca={num_hand_pca}")
        #: (2, P, 45) hand PCA bases (left, right) of the file, first P rows.
        self.hand_components = torch.as_tensor(comps[:, :num_hand_pca])
        #: (F, 3) int64 triangle faces.
        self.faces = np.asarray(first.faces, dtype=np.int64)
        self.num_vertices = int(first.v_template.shape[0])

    # ------------------------------------------------------------------ build
    @classmethod
    def from_config(cls, paths: Iterable[os.PathLike | str] | None = None, **overrides) -> "BodyModel":
        """Build from section ``body_model`` of the config files (``overrides``: its keys,
        e.g. ``gender="female"``; see :mod:`demos_ros.core.config`)."""
        return cls.build(BodyModelConfig.from_config(paths, **overrides))

    @classmethod
    def build(cls, cfg: BodyModelConfig = BodyModelConfig(), prior: Optional[PosePrior] = None) -> "BodyModel":
        """Build from a typed ``BodyModelConfig`` (an empty ``model_dir``: the stand-in)."""
        model_dir = cfg.model_dir or standin.ensure_standin()
        return cls(find_model_file(model_dir, cfg.gender), cfg.gender,
                   cfg.num_betas, cfg.num_hand_pca, prior)

    @property
    def is_standin(self) -> bool:
        """True when the loaded file is the project's procedural stand-in."""
        return self._standin_version is not None

    def layer(self, batch_size: int):
        """The ``smplx.SMPLX`` layer for ``batch_size`` (created once, then cached)."""
        layer = self._layers.get(batch_size)
        if layer is None:
            import smplx  # heavy import, deferred
            ext = self.model_file.suffix.lstrip(".")
            # smplx prints shape-space warnings with print(); keep them in the log
            buf = io.StringIO()
            with contextlib.redirect_stdout(buf):
                layer = smplx.SMPLX(
                    str(self.model_file.parent), gender=self.gender, ext=ext,
                    num_betas=self.num_betas, num_expression_coeffs=10,
                    use_pca=False, num_pca_comps=45, flat_hand_mean=True,
                    batch_size=batch_size)
            if buf.getvalue().strip():
                log.debug("smplx: %s", buf.getvalue().strip())
            layer.requires_grad_(False)
            layer.eval()
            self._layers[batch_size] = layer
        return layer

    def rest_template(self) -> tuple[np.ndarray, np.ndarray]:
        """Mean-shape rest ``(vertices (V, 3), joints (55, 3))`` in SMPL-X's frame (y up)."""
        layer = self.layer(1)
        v = layer.v_template.detach().cpu().numpy().astype(np.float64)
        return v, layer.J_regressor.detach().cpu().numpy().astype(np.float64) @ v

    # ---------------------------------------------------------------- helpers
    def hand_pca_to_axis_angle(self, pca: torch.Tensor) -> torch.Tensor:
        """(B, 2, P) PCA coefficients -> (B, 2, 15, 3) axis-angle (flat hand mean)."""
        B = pca.shape[0]
        comps = self.hand_components.to(pca.dtype)                       # (2, P, 45)
        return torch.einsum("bhp,hpk->bhk", pca, comps).reshape(B, 2, J.NUM_HAND_JOINTS, 3)

    def hand_axis_angle_to_pca(self, aa: ArrayLike) -> torch.Tensor:
        """(B, 2, 15, 3) axis-angle -> (B, 2, P) least-squares PCA coefficients."""
        aa = _to_tensor(aa, "hand_pose")
        B = aa.shape[0]
        comps = self.hand_components.to(aa.dtype)                        # (2, P, 45)
        pinv = torch.linalg.pinv(comps)                                  # (2, 45, P)
        return torch.einsum("bhk,hkp->bhp", aa.reshape(B, 2, -1), pinv)

    def _root_matrix(self, r: torch.Tensor, B: int) -> torch.Tensor:
        _check(r, "r", B, ((6,), (3,), (3, 3)))
        if r.shape[1:] == (6,):
            return rotations.rot6d_to_matrix(r)
        if r.shape[1:] == (3,):
            return rotations.axis_angle_to_matrix(r)
        return r

    def _body_pose(self, body_pose, B: int, dtype, prior) -> torch.Tensor:
        if body_pose is None:
            return torch.zeros(B, J.NUM_BODY_JOINTS * 3, dtype=dtype)
        bp = _to_tensor(body_pose, "body_pose", dtype)
        _check(bp, "body_pose", B, ((J.NUM_BODY_JOINTS, 3), (J.NUM_BODY_JOINTS * 3,),
                                    (BODY_LATENT_DIM,)))
        if bp.shape[1:] == (BODY_LATENT_DIM,):
            prior = prior if prior is not None else self.prior
            if prior is None:
                raise BodyModelError(
                    "body_pose is a (B, 32) latent but no pose prior was given; pass "
                    "prior=VPoser(...) to BodyModel or forward(), or give (B, 21, 3) axis-angle")
            decoded = prior.decode(bp)
            if isinstance(decoded, Mapping):  # VPoser returns {'pose_body': ..., ...}
                decoded = decoded["pose_body"]
            bp = decoded.to(dtype)
            _check(bp, "prior.decode(body_pose)", B, ((J.NUM_BODY_JOINTS, 3),))
        return bp.reshape(B, J.NUM_BODY_JOINTS * 3)                      # (B, 63)

    def _hand_pose(self, hand_pose, B: int, dtype) -> torch.Tensor:
        if hand_pose is None:
            return torch.zeros(B, 2, J.NUM_HAND_JOINTS * 3, dtype=dtype)
        hp = _to_tensor(hand_pose, "hand_pose", dtype)
        _check(hp, "hand_pose", B, ((2, self.num_hand_pca), (2, J.NUM_HAND_JOINTS, 3)))
        if hp.shape[1:] == (2, self.num_hand_pca):
            hp = self.hand_pca_to_axis_angle(hp)
        return hp.reshape(B, 2, J.NUM_HAND_JOINTS * 3)                   # (B, 2, 45)

    # ---------------------------------------------------------------- forward
    def forward_smplx(self, betas: torch.Tensor, body_pose: torch.Tensor,
                      hand_pose: torch.Tensor):
        """Raw smplx forward (zero root orientation and translation).

        ``betas (B, num_betas)``, ``body_pose (B, 63)``, ``hand_pose (B, 2, 45)``
        -> smplx output in SMPL-X's own frame (y up).
        """
        B = betas.shape[0]
        layer = self.layer(B)
        zeros3 = torch.zeros(B, 3, dtype=betas.dtype)
        return layer(betas=betas, global_orient=zeros3, body_pose=body_pose,
                     left_hand_pose=hand_pose[:, 0], right_hand_pose=hand_pose[:, 1],
                     transl=zeros3, expression=torch.zeros(B, 10, dtype=betas.dtype),
                     jaw_pose=zeros3, leye_pose=zeros3, reye_pose=zeros3,
                     return_verts=True)

    def forward(self, params: BodyParams, prior: Optional[PosePrior] = None) -> BodyOutput:
        """Joints (B, 55, 3) and vertices (B, V, 3) in the world frame."""
        t = _to_tensor(params.t, "t")
        if t.ndim != 2:
            raise BodyModelError(f"t: expected shape (B, 3), got {tuple(t.shape)}")
        B = t.shape[0]
        _check(t, "t", B, ((3,),))
        dtype = t.dtype
        R_root = self._root_matrix(_to_tensor(params.r, "r", dtype), B)     # (B, 3, 3)
        if params.betas is None:
            betas = torch.zeros(B, self.num_betas, dtype=dtype)
        else:
            betas = _to_tensor(params.betas, "betas", dtype)
            _check(betas, "betas", B, ((self.num_betas,),))
        body_pose = self._body_pose(params.body_pose, B, dtype, prior)     # (B, 63)
        hand_pose = self._hand_pose(params.hand_pose, B, dtype)            # (B, 2, 45)
        out = self.forward_smplx(betas, body_pose, hand_pose)
        joints = out.joints[:, :J.NUM_JOINTS]                              # (B, 55, 3)
        j0 = joints[:, 0]                                                  # (B, 3)
        return BodyOutput(joints=smplx_to_world(joints, j0, R_root, t),
                          vertices=smplx_to_world(out.vertices, j0, R_root, t),
                          R_root=R_root)

    __call__ = forward

    def rest_pelvis_height(self, betas: Optional[ArrayLike] = None) -> ArrayLike:
        """Pelvis height above the lowest vertex of the rest body, metres.

        ``betas (B, num_betas)`` or ``(num_betas,)`` (None = mean shape) ->
        ``(B,)`` or a float, numpy unless ``betas`` is a tensor.
        """
        as_torch = isinstance(betas, torch.Tensor)
        b = (torch.zeros(self.num_betas) if betas is None
             else _to_tensor(betas, "betas"))
        single = b.ndim == 1
        b = b.reshape(1, -1) if single else b
        _check(b, "betas", b.shape[0], ((self.num_betas,),))
        B = b.shape[0]
        with torch.no_grad() if not b.requires_grad else contextlib.nullcontext():
            out = self.forward_smplx(b, torch.zeros(B, J.NUM_BODY_JOINTS * 3),
                                     torch.zeros(B, 2, J.NUM_HAND_JOINTS * 3))
            h = out.joints[:, 0, 1] - out.vertices[:, :, 1].min(dim=1).values   # (B,)
        if as_torch:
            return h[0] if single else h
        h = h.detach().cpu().numpy().astype(np.float64)
        return float(h[0]) if single else h
