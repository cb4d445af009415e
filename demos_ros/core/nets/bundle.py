"""A set of trained networks in one directory: GoalNet, RouteNet, PoseNet and the pose prior.

    networks/
      goalnet.pt  routenet.pt  posenet.pt     demos_ros.core.nets.checkpoint files (sha256 inside)
      prior.pt                                the pose prior θp <-> body pose (VPoser v2 state dict)
      SHA256SUMS                              optional: "<sha256>  <file>" per file, checked on load

``python -m demos_ros.core.train`` writes the first four; ``python -m
demos_ros.core.train ship`` writes a set in float16 with its ``SHA256SUMS``.
The set the package ships lives in :func:`shipped_weights_dir` (``demos_ros/weights``,
model card ``MODEL_CARD.md`` beside it)::

    nets = load_networks()                         # the shipped weights, checksums checked
    nets = load_networks("/tmp/ckpt", name="Ours") # a training run's directory

A missing, corrupt or mismatched file raises :class:`CheckpointError` naming
it (and what to do); nothing is loaded half.
"""
from __future__ import annotations

import hashlib
import os
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Optional

from demos_ros.core.body.prior import PriorCheckpointError, VPoser
from demos_ros.core.constants import START_POSE_DIM
from demos_ros.core.nets.checkpoint import CheckpointError
from demos_ros.core.nets.goalnet import GoalNet
from demos_ros.core.nets.posenet import PoseNet
from demos_ros.core.nets.routenet import RouteNet

__all__ = ["GOAL_FILE", "MANIFEST_FILE", "NETWORK_FILES", "POSE_FILE", "PRIOR_FILE", "ROUTE_FILE", "Networks",
           "load_networks", "load_prior", "shipped_weights_dir", "verify_manifest", "write_manifest"]

GOAL_FILE, ROUTE_FILE, POSE_FILE, PRIOR_FILE = "goalnet.pt", "routenet.pt", "posenet.pt", "prior.pt"
NETWORK_FILES = (GOAL_FILE, ROUTE_FILE, POSE_FILE, PRIOR_FILE)
MANIFEST_FILE = "SHA256SUMS"


def shipped_weights_dir() -> Path:
    """``demos_ros/weights``: the trained set the package ships (``DEMOS_ROS_WEIGHTS_DIR`` replaces it)."""
    env = os.environ.get("DEMOS_ROS_WEIGHTS_DIR")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2] / "weights"


@dataclass
class Networks:
    """The networks of one directory (eval mode) and the prior their θp belong to."""

    name: str
    directory: Path
    goal: GoalNet
    route: RouteNet
    pose: PoseNet
    prior: VPoser

    @property
    def num_points(self) -> int:
        """Scene points the scene encoder reads (the nearest K1)."""
        return int(self.route.config.scene.num_points)


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def write_manifest(directory: os.PathLike | str, files: Iterable[str] = NETWORK_FILES) -> Path:
    """Write ``directory/SHA256SUMS`` (``sha256sum`` format) for ``files`` of it."""
    d = Path(directory)
    lines = [f"{_sha256(d / f)}  {f}" for f in files]
    path = d / MANIFEST_FILE
    path.write_text("\n".join(lines) + "\n")
    return path


def verify_manifest(directory: os.PathLike | str) -> list[str]:
    """Check every file ``directory/SHA256SUMS`` lists; returns their names ([] without a manifest).

    Raises :class:`CheckpointError` naming the first missing or changed file."""
    d = Path(directory)
    manifest = d / MANIFEST_FILE
    if not manifest.is_file():
        return []
    names = []
    for n, line in enumerate(manifest.read_text().splitlines(), 1):
        if not line.strip():
            continue
        digest, sep, name = line.partition("  ")
        if not sep or len(digest) != 64:
            raise CheckpointError(f"{manifest}:{n}: not a '<sha256>  <file>' line")
        f = d / name.strip()
        if not f.is_file():
            raise CheckpointError(f"{f} is missing (listed in {manifest}); restore it, e.g. `git checkout -- {f}`")
        if _sha256(f) != digest:
            raise CheckpointError(f"{f}: sha256 differs from {manifest}: the file is corrupt or was replaced; "
                                  f"restore it (e.g. `git checkout -- {f}`) or train and ship a new set")
        names.append(name.strip())
    return names


def load_prior(path: os.PathLike | str) -> VPoser:
    """The pose prior that decodes θ̂p (eval mode); :class:`CheckpointError` naming the file when it cannot be read."""
    p = Path(path)
    if not p.exists():
        raise CheckpointError(f"pose prior {p} does not exist (pass --prior, or put {PRIOR_FILE} beside the networks)")
    try:
        return VPoser.from_checkpoint(p).eval().requires_grad_(False)
    except (PriorCheckpointError, RuntimeError, EOFError, pickle.UnpicklingError, KeyError, ValueError) as exc:
        raise CheckpointError(f"pose prior {p}: unreadable ({type(exc).__name__}: {str(exc).splitlines()[0]})") from exc


def load_networks(directory: Optional[os.PathLike | str] = None, name: Optional[str] = None,
                  prior: Optional[os.PathLike | str | VPoser] = None) -> Networks:
    """The three networks and the prior of ``directory`` (default :func:`shipped_weights_dir`).

    ``prior`` replaces ``directory/prior.pt`` (a path or a loaded prior); ``name``
    labels the set (default: the directory's name).  The manifest, when there
    is one, is checked first; :class:`CheckpointError` names a missing,
    corrupt or mismatched file.
    """
    d = Path(directory) if directory is not None else shipped_weights_dir()
    if not d.is_dir():
        raise CheckpointError(f"checkpoint directory {d} does not exist")
    verify_manifest(d)
    goal = GoalNet.from_checkpoint(d / GOAL_FILE)
    route = RouteNet.from_checkpoint(d / ROUTE_FILE)
    pose = PoseNet.from_checkpoint(d / POSE_FILE)
    want = sum(route.condition_dim) + START_POSE_DIM + pose.config.pose.route_feature
    if pose.cond_dim != want:
        raise CheckpointError(f"{d / POSE_FILE}: PoseNet reads a {pose.cond_dim}-d condition but "
                              f"{d / ROUTE_FILE} gives f_s ⊕ f_g of {route.condition_dim} (+ f_sp, f_r = {want}); "
                              "the two were not trained together")
    if not isinstance(prior, VPoser):
        prior = load_prior(d / PRIOR_FILE if prior is None else prior)
    return Networks(name or d.name, d, goal, route, pose, prior)
