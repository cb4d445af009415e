"""Training GoalNet, RouteNet and PoseNet on a generated dataset (paper §3.3, §4.1), with the shared loop.

    data = open_data(root, nets_cfg.scene, perception_cfg)       # train split trains, test split validates
    prior = load_prior("/tmp/ckpt/prior.pt")                      # frozen θp encoder/decoder
    goal = train_network("goalnet", data, nets_cfg, cfg.goalnet, out_dir, procs, prior=prior)
    route = train_network("routenet", data, nets_cfg, cfg.routenet, out_dir, procs, prior=prior)
    pose = train_network("posenet", data, nets_cfg, cfg.posenet, out_dir, procs, prior=prior,
                         route_net=route.model, body_model=BodyModel.from_config())

Data: :class:`~demos_ros.core.dataset.torch_dataset.DemosDataset` over the
dataset's ``train`` split (validation: its ``test`` split, scenes never trained
on), with the SAP/BEP maps (stored in the dataset when it was generated with
``--perception``, else computed per sample) and the ``num_points`` scene points
nearest to the pelvis for the point MLP (only the parts the scene
configuration switches on).  Each batch goes through
:func:`~demos_ros.core.nets.inputs.network_inputs`: θp comes from the
dataset's latents when it stores them, else from the frozen prior's encoder
mean -- the prior must then be the one the latents were written with.

Objectives (:mod:`demos_ros.core.nets.losses`): GoalNet ``L_goal`` on the
recorded goal; RouteNet ``L_route`` on the recorded route; PoseNet ``L_pose``
*teacher-forced*: its condition and its decoder read the recorded route
``R_{1:k}`` (the paper's PoseNet is conditioned on the route), and its scene
and start-goal features come from a trained RouteNet's ``encode``, frozen
(PoseNet reuses those features at inference, so it is trained on the very
features it will see); L_joint and L_vert decode θ̂p with the frozen prior and
skin the joints and the vertex subset of ``nets.loss.vert_subset``.

Files in ``out_dir`` besides the loop's ``NAME.last.pt`` and
``NAME_losses.csv/json/png``: ``NAME.pt``, the trained network as a
:mod:`demos_ros.core.nets.checkpoint` file (float16 with
``store_fp16``), read by ``GoalNet/RouteNet/PoseNet.from_checkpoint``.
"""
from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any, Callable, Optional

import torch
import torch.distributed as dist
from torch import nn

from demos_ros.core.body.model import BodyModel
from demos_ros.core.body.prior import VPoser
from demos_ros.core.body.skinning import SkinningTables
from demos_ros.core.dataset.reader import DatasetReader
from demos_ros.core.dataset.torch_dataset import DemosDataset
from demos_ros.core.nets.checkpoint import save_network
from demos_ros.core.nets.config import NetsConfig, SceneConfig
from demos_ros.core.nets.goalnet import GoalNet
from demos_ros.core.nets.inputs import network_inputs
from demos_ros.core.nets.losses import PoseLoss, goal_loss, route_loss
from demos_ros.core.nets.posenet import PoseNet
from demos_ros.core.nets.routenet import RouteNet
from demos_ros.core.perception import PerceptionConfig
from demos_ros.core.train.config import NetTrainConfig
from demos_ros.core.train.distributed import Processes
from demos_ros.core.train.loop import FitResult, TrainError, fit

__all__ = ["NAMES", "NetData", "barrier", "load_prior", "open_data", "train_network", "weights_file"]

#: The networks, in the order ``all`` trains them (PoseNet reads the trained RouteNet).
NAMES = ("goalnet", "routenet", "posenet")
CLASSES = {"goalnet": GoalNet, "routenet": RouteNet, "posenet": PoseNet}


def weights_file(out_dir: os.PathLike | str, name: str) -> Path:
    """``NAME.pt``: the trained network (:mod:`demos_ros.core.nets.checkpoint`)."""
    return Path(out_dir) / f"{name}.pt"


@dataclasses.dataclass(frozen=True)
class NetData:
    """The samples a network trains and validates on."""

    root: Path
    train: DemosDataset
    test: Optional[DemosDataset]     # None when the dataset has no test split
    has_latent: bool                 # θp stored with the samples (else the prior encodes the poses)
    perception: str                  # how the SAP/BEP maps are had: stored, compute or none


def open_data(root: os.PathLike | str, scene: SceneConfig, perception_cfg: PerceptionConfig = PerceptionConfig()
              ) -> NetData:
    """DemosDatasets of the train and test splits with what ``scene`` switches on (maps, nearest points)."""
    root = Path(root)
    reader = DatasetReader(root)
    mode = "none"
    if scene.use_sap or scene.use_bep:
        mode = "stored" if reader.has_perception else "compute"
        if (perception_cfg.L1, perception_cfg.L2) != tuple(scene.sap_shape) or perception_cfg.M != scene.bep_size:
            raise TrainError(f"nets.scene expects SAP {tuple(scene.sap_shape)} and BEP {scene.bep_size}^2 maps, "
                             f"perception makes {perception_cfg.L1}x{perception_cfg.L2} and {perception_cfg.M}^2")
    crop = scene.num_points if scene.use_points else 0
    kw = dict(crop_points=crop, perception=mode, perception_cfg=perception_cfg)
    train = DemosDataset(root, "train", **kw)
    if len(train) == 0:
        raise TrainError(f"{root} has no training samples (empty train split); generate more scenes")
    test = DemosDataset(root, "test", **kw)
    return NetData(root, train, test if len(test) else None, reader.has_latent, mode)


def load_prior(path: os.PathLike | str) -> VPoser:
    """The frozen pose prior of ``path`` (a ``prior.pt`` of ``train prior`` or VPoser v2 weights)."""
    if not Path(path).exists():
        raise TrainError(f"pose prior {path} does not exist; train one with `python -m demos_ros.core.train prior "
                         "--dataset DIR --out DIR` and pass --prior DIR/prior.pt")
    return VPoser.from_checkpoint(path).eval().requires_grad_(False)


def barrier(procs: Processes) -> None:
    """Wait for every process (files rank 0 writes are read by all after this)."""
    if procs.distributed:
        dist.barrier()


def _floats(total: torch.Tensor, terms: dict[str, torch.Tensor]) -> dict[str, float]:
    return {"loss": float(total.detach()), **{k: float(v) for k, v in terms.items()}}


def _pose_loss_on(loss: PoseLoss, device: torch.device) -> PoseLoss:
    """The same L_pose with its skinning tables on ``device``."""
    if device.type == "cpu":
        return loss
    tables = SkinningTables(**{f.name: getattr(loss.tables, f.name).to(device)
                               for f in dataclasses.fields(SkinningTables)})
    return PoseLoss(loss.prior, tables, loss.hand_components.to(device), loss.lambdas, loss.velocity_weight)


def _objective(name: str, cfg: NetsConfig, prior: Optional[VPoser], route_net: Optional[RouteNet],
               pose_loss: Optional[PoseLoss]) -> Callable[[nn.Module, Any], tuple[torch.Tensor, dict[str, float]]]:
    """The loop's ``loss_fn(net, batch)`` of one network."""
    num_points = cfg.scene.num_points
    lambda1 = cfg.loss.lambdas[0]

    def no_future_pose(batch):
        """GoalNet and RouteNet never read P_{1:k}: the prior does not encode it for them."""
        return {k: v for k, v in batch.items() if k not in ("pose", "latent", "hand")}

    def goal(net, batch):
        x, _ = network_inputs(no_future_pose(batch), prior, num_points)
        total, terms = goal_loss(net(x), x, lambda1)                                 # L_goal
        return total, _floats(total, terms)

    def route(net, batch):
        x, _ = network_inputs(no_future_pose(batch), prior, num_points)
        t_hat, r_hat = net(x)                                                        # (B, K, 3), (B, K, 6)
        total, terms = route_loss(t_hat, r_hat, x)                                   # L_route
        return total, _floats(total, terms)

    def pose(net, batch):
        x, _ = network_inputs(batch, prior, num_points)
        with torch.no_grad():
            c = route_net.encode(x)                                                  # frozen f_s, f_g, f_sp
        total, terms = pose_loss(net(x, c), x)                                       # L_pose, teacher-forced route
        return total, _floats(total, terms)

    return {"goalnet": goal, "routenet": route, "posenet": pose}[name]


def train_network(name: str, data: NetData, cfg: NetsConfig, settings: NetTrainConfig, out_dir: os.PathLike | str,
                  procs: Processes = Processes(), *, prior: Optional[VPoser] = None,
                  route_net: Optional[RouteNet] = None, body_model: Optional[BodyModel] = None,
                  resume: bool = False, progress: bool = True, meta: Optional[dict] = None) -> FitResult:
    """Train one of :data:`NAMES` with the shared loop and write ``NAME.pt`` (rank 0).

    ``prior`` is needed when the dataset stores no latents, and always for
    PoseNet (L_joint, L_vert); PoseNet also needs the trained ``route_net``
    (built from the same ``cfg.scene`` and ``cfg.route``) and a ``body_model``.
    """
    if name not in NAMES:
        raise ValueError(f"unknown network {name!r}; one of {list(NAMES)}")
    if prior is None and (name == "posenet" or not data.has_latent):
        why = "L_joint and L_vert decode θ̂p with it" if name == "posenet" else \
            f"{data.root} stores no θp latents, the prior's encoder gives them"
        raise TrainError(f"{name} needs the pose prior ({why}); pass --prior CKPT (python -m demos_ros.core.train "
                         "prior trains one)")
    pose_loss = None
    if name == "posenet":
        if route_net is None or body_model is None:
            raise TrainError("posenet needs the trained RouteNet (its frozen encoder) and the body model")
        rc = getattr(route_net, "config", None)
        if rc is None or rc.scene != cfg.scene or rc.route.goal_feature != cfg.route.goal_feature:
            raise TrainError("the RouteNet given to posenet was trained with another nets.scene / nets.route "
                             "configuration; train PoseNet with the configuration RouteNet was trained with")
        route_net = route_net.to(procs.device).eval().requires_grad_(False)
        pose_loss = _pose_loss_on(PoseLoss.build(body_model, prior, cfg.loss), procs.device)
    if prior is not None:
        prior = prior.to(procs.device)
    torch.manual_seed(settings.seed)                                                 # initial weights
    if name == "posenet":
        net = PoseNet.build(cfg, *route_net.condition_dim)
    else:
        net = CLASSES[name].build(cfg)
    optimizer = torch.optim.Adam(net.parameters(), lr=settings.lr, weight_decay=settings.weight_decay)
    meta = {"nets": dataclasses.asdict(cfg), "dataset": str(data.root), "train_samples": len(data.train),
            "perception": data.perception, **(meta or {})}
    result = fit(name, net, data.train, _objective(name, cfg, prior, route_net, pose_loss), optimizer, settings,
                 out_dir, procs, val_set=data.test, resume=resume, progress=progress,
                 num_workers=settings.num_workers, meta=meta)
    if procs.is_main:
        final = result.history[-1] if result.history else {}
        save_network(result.model.to("cpu"), weights_file(out_dir, name), cfg, half=settings.store_fp16,
                     meta={**meta, "epochs": settings.epochs, "lr": settings.lr, "final": final})
        result.model.to(procs.device)
    return result
