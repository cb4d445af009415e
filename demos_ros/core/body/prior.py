"""Body-pose prior: a VAE with the VPoser v2 architecture (theta_p in R^32).

DEMOS (section 3.1) represents the body pose by ``theta_p in R^32``, the
latent code of a VPoser-style prior over the 21 SMPL-X body joints
(``pose_body``: 21 x 3 axis-angle, pelvis/root excluded).  This module holds

* :class:`VPoser` -- the network.  Its module tree and parameter names match
  VPoser v2 (``human_body_prior``, model ``V02_05``) so that a real VPoser v2
  checkpoint loads by name with :meth:`VPoser.from_checkpoint`::

      encoder_net: 0 flatten, 1 BatchNorm1d(63), 2 Linear(63, 512), 3 LeakyReLU,
                   4 BatchNorm1d(512), 5 Dropout(0.1), 6 Linear(512, 512),
                   7 Linear(512, 512), 8 Normal head {mu: Linear(512, 32),
                   logvar: Linear(512, 32)} -> Normal(mu, softplus(logvar))
      decoder_net: 0 Linear(32, 512), 1 LeakyReLU, 2 Dropout(0.1),
                   3 Linear(512, 512), 4 LeakyReLU, 5 Linear(512, 126),
                   6 6-D -> rotation matrix (Gram-Schmidt)

  Note the names: VPoser calls the scale branch ``logvar`` although the
  scale of the Normal is ``softplus(logvar(x))`` (not ``exp(logvar / 2)``);
  we keep the name and the semantics so real weights mean the same thing.

  6-D layout of the decoder output: VPoser reads each joint's 6 numbers as a
  row-major 3 x 2 matrix, i.e. column 0 is elements ``(0, 2, 4)`` and
  column 1 is ``(1, 3, 5)``.  The project's convention
  (:mod:`demos_ros.core.rotations`) is ``concat(column 0, column 1)``; the
  decoder converts between the two explicitly (:func:`vposer6d_to_rot6d`).

* :func:`train_prior` -- training code for the project's own prior on its
  own motion data (the real VPoser weights are licence-gated): Adam,
  reconstruction on rotation matrices (chordal + geodesic) plus a weighted
  KL divergence to N(0, I).

Hands
-----
The hand pose ``theta_h in R^24`` of the paper is NOT modelled here: it is
12 PCA coefficients per hand, ``theta_h = concat(left[12], right[12])``,
mapped to 15 x 3 axis-angle per hand by the body model's hand PCA basis
(``demos_ros.core.body.model``; smplx ``use_pca=True, num_pca_comps=12``).
:func:`split_hand_pca` documents and performs that split.
"""
from __future__ import annotations

import dataclasses
import logging
import math
import os
from pathlib import Path
from typing import Any, Iterable, Mapping, NamedTuple

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from demos_ros.core import rotations
from demos_ros.core.constants import BODY_LATENT_DIM, HAND_PCA_DIM, NUM_BODY_JOINTS, NUM_HAND_PCA
from demos_ros.core.config import load_section

log = logging.getLogger(__name__)

#: Hidden width of VPoser v2 (``num_neurons``).
NUM_NEURONS = 512
#: Prefix of the VPoser weights inside a VPoser v2 Lightning checkpoint.
LIGHTNING_PREFIX = "vp_model."


class PriorCheckpointError(ValueError):
    """A pose-prior checkpoint cannot be read or does not match the architecture."""


# --------------------------------------------------------------------------
# Building blocks (named and ordered as in VPoser v2)
# --------------------------------------------------------------------------
class BatchFlatten(nn.Module):
    """(B, ...) -> (B, prod(...))."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x.reshape(x.shape[0], -1)


class NormalDistDecoder(nn.Module):
    """Features -> Normal(mu, softplus(logvar)) over the latent."""

    def __init__(self, num_feat_in: int, latent_dim: int):
        super().__init__()
        self.mu = nn.Linear(num_feat_in, latent_dim)
        self.logvar = nn.Linear(num_feat_in, latent_dim)  # softplus -> scale

    def forward(self, x: torch.Tensor) -> torch.distributions.Normal:
        return torch.distributions.Normal(self.mu(x), F.softplus(self.logvar(x)))


def vposer6d_to_rot6d(d: torch.Tensor) -> torch.Tensor:
    """(..., 6) VPoser row-major 3x2 layout -> (..., 6) project layout (column 0, column 1)."""
    m = d.reshape(*d.shape[:-1], 3, 2)  # (..., 3 rows, 2 columns)
    return m.transpose(-1, -2).reshape(*d.shape[:-1], 6)  # (..., [col0, col1])


class ContinousRotReprDecoder(nn.Module):
    """(B, J*6) VPoser-layout 6-D -> (B, J, 3, 3) rotation matrices.

    (The spelling of the class follows VPoser; it holds no parameters.)
    """

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        B = x.shape[0]
        d = x.reshape(B, -1, 6)  # (B, J, 6)
        return rotations.rot6d_to_matrix(vposer6d_to_rot6d(d))  # (B, J, 3, 3)


# --------------------------------------------------------------------------
# The prior
# --------------------------------------------------------------------------
class VPoser(nn.Module):
    """VPoser v2 architecture: pose_body (B, 21, 3) <-> theta_p (B, 32)."""

    def __init__(
        self,
        num_neurons: int = NUM_NEURONS,
        latent_dim: int = BODY_LATENT_DIM,
        dropout: float = 0.1,
    ):
        super().__init__()
        if num_neurons <= 0 or latent_dim <= 0:
            raise ValueError(
                f"VPoser: num_neurons and latent_dim must be positive, got {num_neurons}, {latent_dim}"
            )
        if not 0.0 <= dropout < 1.0:
            raise ValueError(f"VPoser: dropout must be in [0, 1), got {dropout}")
        self.num_joints = NUM_BODY_JOINTS
        self.latent_dim = latent_dim
        self.num_neurons = num_neurons
        n_features = self.num_joints * 3  # 63
        self.encoder_net = nn.Sequential(
            BatchFlatten(),
            nn.BatchNorm1d(n_features),
            nn.Linear(n_features, num_neurons),
            nn.LeakyReLU(),
            nn.BatchNorm1d(num_neurons),
            nn.Dropout(dropout),
            nn.Linear(num_neurons, num_neurons),
            nn.Linear(num_neurons, num_neurons),
            NormalDistDecoder(num_neurons, latent_dim),
        )
        self.decoder_net = nn.Sequential(
            nn.Linear(latent_dim, num_neurons),
            nn.LeakyReLU(),
            nn.Dropout(dropout),
            nn.Linear(num_neurons, num_neurons),
            nn.LeakyReLU(),
            nn.Linear(num_neurons, self.num_joints * 6),
            ContinousRotReprDecoder(),
        )

    # -- inference ---------------------------------------------------------
    def encode(self, pose_body: torch.Tensor) -> torch.distributions.Normal:
        """(B, 21, 3) or (B, 63) axis-angle -> q(theta_p | pose), a Normal over (B, 32)."""
        B = pose_body.shape[0]
        if pose_body.reshape(B, -1).shape[1] != self.num_joints * 3:
            raise ValueError(
                f"VPoser.encode: expected pose_body of shape (B, 21, 3) or (B, 63), "
                f"got {tuple(pose_body.shape)}"
            )
        return self.encoder_net(pose_body)

    def decode_matrot(self, theta_p: torch.Tensor) -> torch.Tensor:
        """theta_p (B, 32) -> (B, 21, 3, 3) body joint rotation matrices."""
        if theta_p.ndim != 2 or theta_p.shape[1] != self.latent_dim:
            raise ValueError(
                f"VPoser.decode: expected theta_p of shape (B, {self.latent_dim}), "
                f"got {tuple(theta_p.shape)}"
            )
        return self.decoder_net(theta_p)  # (B, 21, 3, 3)

    def decode(self, theta_p: torch.Tensor) -> torch.Tensor:
        """theta_p (B, 32) -> pose_body (B, 21, 3) axis-angle.

        This is the pose-prior interface of the body model
        (``demos_ros.core.body.model.PosePrior``); :meth:`decode_matrot`
        gives the rotation matrices.
        """
        return rotations.matrix_to_axis_angle(self.decode_matrot(theta_p))

    def forward(self, pose_body: torch.Tensor) -> dict[str, Any]:
        """Encode, sample theta_p with the reparameterisation trick, decode."""
        q_z = self.encode(pose_body)
        theta_p = q_z.rsample()  # (B, 32)
        R = self.decode_matrot(theta_p)  # (B, 21, 3, 3)
        return {"pose_body": rotations.matrix_to_axis_angle(R), "pose_body_matrot": R,
                "q_z": q_z, "theta_p": theta_p}

    @torch.no_grad()
    def sample(self, num: int, generator: torch.Generator | None = None) -> torch.Tensor:
        """Decode ``num`` draws of theta_p ~ N(0, I) -> (num, 21, 3) axis-angle."""
        p = next(self.parameters())
        z = torch.randn(num, self.latent_dim, generator=generator, dtype=p.dtype, device=p.device)
        return self.decode(z)

    # -- saving / loading --------------------------------------------------
    def save(self, path: os.PathLike | str) -> Path:
        """Write the weights as a plain state dict (VPoser v2 names); reload with :meth:`from_checkpoint`."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        torch.save(self.state_dict(), path)
        return path

    @classmethod
    def from_state_dict(cls, state: Mapping[str, torch.Tensor], **kwargs: Any) -> "VPoser":
        """Build from a state dict with VPoser v2 names; see :meth:`from_checkpoint`."""
        model = cls(**kwargs)
        _load_by_name(model, state, source="state dict")
        return model.eval()

    @classmethod
    def from_checkpoint(
        cls,
        path: os.PathLike | str,
        map_location: str | torch.device = "cpu",
        trust_file: bool = False,
    ) -> "VPoser":
        """Load real VPoser v2 weights (or the project's own) by parameter name.

        ``path`` may be
        * a PyTorch Lightning ``.ckpt`` as written by VPoser v2 training
          (``{'state_dict': {'vp_model.encoder_net.1.weight': ...}, ...}``);
          keys not under ``vp_model.`` belong to the trainer (e.g. a body
          model) and are ignored;
        * a plain state dict (``torch.save(model.state_dict())``), with or
          without the ``vp_model.`` prefix;
        * a VPoser experiment directory (``V02_05/``): the newest
          ``snapshots/*.ckpt`` in it is used.

        Files are first read with ``torch.load(weights_only=True)``.  Lightning
        checkpoints that also pickle Python objects (hyper-parameters) need
        ``trust_file=True``, which unpickles arbitrary objects -- only do that
        for files from a source you trust.  The hidden width and latent size
        are inferred from the weights.  Missing or unexpected parameters raise
        :class:`PriorCheckpointError` naming them.
        """
        file = _resolve_checkpoint(Path(path))
        blob = _torch_load(file, map_location, trust_file)
        state = _extract_state_dict(blob, file)
        try:
            num_neurons = int(state["encoder_net.2.weight"].shape[0])
            latent_dim = int(state["encoder_net.8.mu.weight"].shape[0])
        except KeyError as exc:
            model_keys = sorted(cls().state_dict())
            raise PriorCheckpointError(
                f"{file}: no VPoser v2 weights found (missing {exc.args[0]!r}); "
                f"the file has keys {sorted(state)[:8]}... but a VPoser v2 model needs "
                f"{model_keys[:8]}...; is this a VPoser v2 (V02_05) checkpoint?"
            ) from None
        model = cls(num_neurons=num_neurons, latent_dim=latent_dim)
        _load_by_name(model, state, source=str(file))
        log.info("loaded VPoser prior (%d neurons, %d-d latent) from %s", num_neurons, latent_dim, file)
        return model.eval()


def _resolve_checkpoint(path: Path) -> Path:
    if path.is_dir():
        snaps = sorted((path / "snapshots").glob("*.ckpt"), key=lambda p: p.stat().st_mtime)
        snaps = snaps or sorted(path.glob("*.ckpt"), key=lambda p: p.stat().st_mtime)
        if not snaps:
            raise PriorCheckpointError(
                f"{path}: a VPoser experiment directory must contain snapshots/*.ckpt; none found"
            )
        return snaps[-1]
    if not path.is_file():
        raise PriorCheckpointError(f"pose prior checkpoint {path} does not exist")
    return path


def _torch_load(file: Path, map_location: Any, trust_file: bool) -> Any:
    try:
        return torch.load(file, map_location=map_location, weights_only=True)
    except Exception as exc:  # noqa: BLE001 - re-raised with advice below
        if not trust_file:
            raise PriorCheckpointError(
                f"{file}: cannot be read as a weights-only checkpoint ({type(exc).__name__}: "
                f"{str(exc).splitlines()[0] if str(exc) else ''}). If this is a Lightning "
                f"checkpoint from a source you trust, pass trust_file=True to unpickle it, "
                f"or re-save its state_dict with torch.save."
            ) from exc
    try:
        return torch.load(file, map_location=map_location, weights_only=False)
    except Exception as exc:  # noqa: BLE001
        raise PriorCheckpointError(f"{file}: cannot be read by torch.load: {exc}") from exc


def _extract_state_dict(blob: Any, file: Path) -> dict[str, torch.Tensor]:
    if isinstance(blob, Mapping) and "state_dict" in blob and isinstance(blob["state_dict"], Mapping):
        blob = blob["state_dict"]
    if not isinstance(blob, Mapping):
        raise PriorCheckpointError(
            f"{file}: expected a state dict or a Lightning checkpoint, got {type(blob).__name__}"
        )
    state = {k: v for k, v in blob.items() if isinstance(v, torch.Tensor)}
    prefixed = {k[len(LIGHTNING_PREFIX):]: v for k, v in state.items() if k.startswith(LIGHTNING_PREFIX)}
    if prefixed:
        ignored = sorted(k for k in state if not k.startswith(LIGHTNING_PREFIX))
        if ignored:
            log.debug("%s: ignoring %d non-VPoser entries, e.g. %s", file, len(ignored), ignored[:3])
        return prefixed
    return state


def _load_by_name(model: VPoser, state: Mapping[str, torch.Tensor], source: str) -> None:
    """Copy tensors into ``model`` by name; error on missing/unexpected/mis-shaped entries."""
    own = model.state_dict()
    optional = {k for k in own if k.endswith("num_batches_tracked")}
    missing = sorted(set(own) - set(state) - optional)
    unexpected = sorted(set(state) - set(own))
    wrong_shape = sorted(
        f"{k}: file {tuple(state[k].shape)} vs model {tuple(own[k].shape)}"
        for k in set(own) & set(state)
        if tuple(state[k].shape) != tuple(own[k].shape)
    )
    if missing or unexpected or wrong_shape:
        parts = []
        if missing:
            parts.append(f"missing keys {missing}")
        if unexpected:
            parts.append(f"unexpected keys {unexpected}")
        if wrong_shape:
            parts.append(f"shape mismatches {wrong_shape}")
        raise PriorCheckpointError(
            f"{source}: does not match the VPoser v2 architecture: {'; '.join(parts)}. "
            f"Supply a VPoser v2 (V02_05) checkpoint or one written by train_prior."
        )
    with torch.no_grad():
        for k, v in state.items():
            own[k].copy_(v.to(dtype=own[k].dtype))


def split_hand_pca(theta_h: np.ndarray | torch.Tensor):
    """theta_h (..., 24) -> (left (..., 12), right (..., 12)) PCA coefficients.

    The 12 coefficients per hand are expanded to 15 x 3 axis-angle by the
    body model's hand basis (``demos_ros.core.body.model``), not here.
    """
    if theta_h.shape[-1] != HAND_PCA_DIM:
        raise ValueError(
            f"split_hand_pca: theta_h must end in {HAND_PCA_DIM} "
            f"(12 left + 12 right PCA coefficients), got shape {tuple(theta_h.shape)}"
        )
    return theta_h[..., :NUM_HAND_PCA], theta_h[..., NUM_HAND_PCA:]


# --------------------------------------------------------------------------
# Training the project's own prior
# --------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class PriorTrainConfig:
    """Training settings of the pose prior (``train.prior`` in ``config/train.yaml``).

    Read by :func:`train_prior` and by ``python -m demos_ros.core.train prior``,
    which also uses ``checkpoint_every``.
    """

    epochs: int = 20  # passes over the pose set
    batch_size: int = 256  # VPoser v2 trains with large batches; 256 fits CPU training
    lr: float = 1e-3  # Adam step size (VPoser v2: 1e-3 with decay)
    weight_decay: float = 1e-5  # L2 on the weights (VPoser v2 uses a small weight decay)
    kl_weight: float = 5e-3  # weight of KL(q || N(0, I)); VPoser v2 V02_05 uses 0.005
    matrot_weight: float = 1.0  # weight of the chordal (Frobenius) matrix error
    geodesic_weight: float = 1.0  # weight of the mean geodesic angle (rad)
    num_neurons: int = NUM_NEURONS  # hidden width (VPoser v2: 512)
    latent_dim: int = BODY_LATENT_DIM  # theta_p size (paper: 32)
    dropout: float = 0.1  # as VPoser v2
    seed: int = 0  # torch seed for init, shuffling and sampling
    checkpoint_every: int = 5  # epochs between resumable checkpoints (the training command)

    def __post_init__(self) -> None:
        for name in ("epochs", "batch_size", "num_neurons", "latent_dim", "checkpoint_every"):
            if getattr(self, name) <= 0:
                raise ValueError(f"prior.{name} must be positive, got {getattr(self, name)}")
        for name in ("lr", "kl_weight", "matrot_weight", "geodesic_weight", "weight_decay"):
            if getattr(self, name) < 0:
                raise ValueError(f"prior.{name} must be >= 0, got {getattr(self, name)}")
        if self.lr == 0:
            raise ValueError("prior.lr must be > 0")
        if not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"prior.dropout must be in [0, 1), got {self.dropout}")

    @classmethod
    def from_config(cls, paths: Iterable[os.PathLike | str] | None = None, **overrides) -> "PriorTrainConfig":
        """Load ``train.prior`` (defaults where the yaml is silent; see :mod:`demos_ros.core.config`)."""
        return load_section(cls, "train.prior", paths, overrides)


class TrainedPrior(NamedTuple):
    model: VPoser
    history: list[dict[str, float]]  # one entry per epoch: mean losses


def geodesic_angle(R_a: torch.Tensor, R_b: torch.Tensor, eps: float = 1e-6) -> torch.Tensor:
    """(..., 3, 3) x2 -> (...,) rotation angle of R_a^T R_b in radians (finite gradients)."""
    tr = torch.einsum("...ij,...ij->...", R_a, R_b)  # trace(R_a^T R_b)
    return torch.acos(torch.clamp((tr - 1.0) * 0.5, -1.0 + eps, 1.0 - eps))


def prior_losses(model: VPoser, pose_body: torch.Tensor, R_gt: torch.Tensor, cfg: PriorTrainConfig):
    """Loss terms for one batch; returns (total, {name: value})."""
    out = model(pose_body)
    R = out["pose_body_matrot"]  # (B, 21, 3, 3)
    chordal = ((R - R_gt) ** 2).sum(dim=(-1, -2)).mean()
    geo = geodesic_angle(R, R_gt).mean()
    q_z = out["q_z"]
    prior = torch.distributions.Normal(torch.zeros_like(q_z.loc), torch.ones_like(q_z.scale))
    kl = torch.distributions.kl_divergence(q_z, prior).sum(-1).mean()
    total = cfg.matrot_weight * chordal + cfg.geodesic_weight * geo + cfg.kl_weight * kl
    terms = {"loss": total, "matrot": chordal, "geodesic": geo, "kl": kl}
    return total, {k: float(v.detach()) for k, v in terms.items()}


def train_prior(
    poses: np.ndarray | torch.Tensor,
    cfg: PriorTrainConfig = PriorTrainConfig(),
    model: VPoser | None = None,
) -> TrainedPrior:
    """Train a VPoser-architecture prior on body poses (N, 21, 3) axis-angle.

    Returns the model (in eval mode) and the per-epoch mean losses.  Pass
    ``model`` to fine-tune existing weights.  Runs on the CPU/device the
    model lives on; set ``torch.set_num_threads`` as appropriate beforehand.
    """
    P = torch.as_tensor(np.asarray(poses) if not isinstance(poses, torch.Tensor) else poses)
    if P.ndim == 2 and P.shape[1] == NUM_BODY_JOINTS * 3:
        P = P.reshape(-1, NUM_BODY_JOINTS, 3)
    if P.ndim != 3 or P.shape[1:] != (NUM_BODY_JOINTS, 3):
        raise ValueError(
            f"train_prior: poses must have shape (N, 21, 3) or (N, 63) axis-angle, got {tuple(P.shape)}"
        )
    N = P.shape[0]
    if N < 2:
        raise ValueError(f"train_prior: need at least 2 poses (BatchNorm), got {N}")
    if not torch.isfinite(P).all():
        raise ValueError("train_prior: poses contain NaN or inf")
    # seeded, without disturbing the caller's global torch RNG (CPU)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(cfg.seed)  # init of a new model, dropout and rsample() noise
        model, history = _train_loop(P, cfg, model)
    return TrainedPrior(model, history)


def _train_loop(P: torch.Tensor, cfg: PriorTrainConfig, model: VPoser | None):
    N = P.shape[0]
    gen = torch.Generator().manual_seed(cfg.seed)
    if model is None:
        model = VPoser(num_neurons=cfg.num_neurons, latent_dim=cfg.latent_dim, dropout=cfg.dropout)
    p0 = next(model.parameters())
    P = P.to(dtype=p0.dtype, device=p0.device)
    R_all = rotations.axis_angle_to_matrix(P)  # (N, 21, 3, 3) targets
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    B = min(cfg.batch_size, N)
    history: list[dict[str, float]] = []
    model.train()
    for epoch in range(cfg.epochs):
        order = torch.randperm(N, generator=gen).to(P.device)
        sums: dict[str, float] = {}
        count = 0
        for start in range(0, N - B + 1, B):  # drop the last partial batch (BatchNorm)
            idx = order[start:start + B]
            total, terms = prior_losses(model, P[idx], R_all[idx], cfg)
            opt.zero_grad(set_to_none=True)
            total.backward()
            opt.step()
            for k, v in terms.items():
                sums[k] = sums.get(k, 0.0) + v * len(idx)
            count += len(idx)
        entry = {k: v / count for k, v in sums.items()}
        entry["epoch"] = float(epoch)
        if not math.isfinite(entry["loss"]):
            raise FloatingPointError(
                f"train_prior: loss became {entry['loss']} at epoch {epoch}; lower prior.lr"
            )
        history.append(entry)
        log.debug("prior epoch %d: %s", epoch, entry)
    model.eval()
    return model, history
