"""Shared encoders: the scene feature f_s = f_p ⊕ f_a ⊕ f_b (§3.2) and the start-goal LSTM f_g.

* :class:`SAPEncoder` -> ``f_a (B, 256)``: the lightweight spherical
  convolution over the SAP map ``(B, L1, L2)`` (+ its mask as a second input
  channel).  Each :class:`SphericalConv` layer is a 1-D convolution along the
  longitude ring with wrap padding (the 36 bins are cyclic) followed by a
  1-D convolution along the latitude with zero padding (the poles are not
  neighbours); no layer downsamples, so the pre-pooling features
  (:meth:`SAPEncoder.features`) turn with the map bin by bin.  Angular
  pooling and fully connected layers follow.
* :class:`BEPEncoder` -> ``f_b (B, 128)``: a small 2-D CNN over the
  ``(B, M, M)`` BEV elevation map (+ mask channel).
* :class:`PointEncoder` -> ``f_p``: a PointNet-style shared point MLP with
  masked max pooling over the nearest scene points (body frame).
* :class:`SceneEncoder` concatenates the enabled parts (the ablation rows:
  Backbone = f_p only, +SAP, +BEP).
* :class:`StartGoalEncoder` -> ``f_g (B, 256)``: an LSTM over the two-frame
  start-goal route ``[R_0, R_g]``.

Every encoder is built from explicit sizes; :meth:`SceneEncoder.build` takes
the typed :class:`~demos_ros.core.nets.config.SceneConfig`.
"""
from __future__ import annotations

from typing import Sequence

import torch
from torch import nn
from torch.nn import functional as F

from demos_ros.core.constants import ROT6D_DIM
from demos_ros.core.nets.config import SceneConfig
from demos_ros.core.nets.inputs import NetInputs

__all__ = ["BEPEncoder", "PointEncoder", "SAPEncoder", "SceneEncoder", "SphericalConv", "StartGoalEncoder", "mlp"]

ROUTE_FRAME_DIM = 3 + ROT6D_DIM      # one route frame R = (t, r): 9 numbers


def mlp(sizes: Sequence[int], final_activation: bool = False) -> nn.Sequential:
    """Linear layers of ``sizes`` (in, hidden..., out) with ReLU between them.

    The ReLUs work in place: each one acts on the fresh output of its Linear,
    which nothing else holds (autograd keeps the ReLU's output, not its input)."""
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        layers.append(nn.Linear(a, b))
        if i < len(sizes) - 2 or final_activation:
            layers.append(nn.ReLU(inplace=True))
    return nn.Sequential(*layers)


class SphericalConv(nn.Module):
    """One lightweight spherical convolution layer on ``(B, C, L1 longitude, L2 latitude)``.

    A longitude 1-D convolution (kernel ``(k, 1)``, circular padding on the
    ring) then a latitude 1-D convolution (kernel ``(1, k)``, zero padding),
    each followed by ReLU.  Output ``(B, C_out, L1, L2)``.
    """

    def __init__(self, c_in: int, c_out: int, kernel: int = 3) -> None:
        super().__init__()
        p = kernel // 2
        self.lon = nn.Conv2d(c_in, c_out, (kernel, 1), padding=(p, 0), padding_mode="circular")   # cyclic
        self.lat = nn.Conv2d(c_out, c_out, (1, kernel), padding=(0, p))                           # not cyclic

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.relu(self.lat(F.relu(self.lon(x))))


class SAPEncoder(nn.Module):
    """SAP map ``(B, L1, L2)`` depth (m) + mask -> ``f_a (B, out_dim)``."""

    def __init__(self, shape: tuple[int, int] = (36, 18), channels: Sequence[int] = (16, 32, 32),
                 kernel: int = 3, pool: tuple[int, int] = (3, 3), depth_scale: float = 5.0,
                 out_dim: int = 256) -> None:
        super().__init__()
        self.shape = tuple(shape)
        self.depth_scale = float(depth_scale)
        chans = [2, *channels]                                            # depth, mask
        self.convs = nn.Sequential(*[SphericalConv(a, b, kernel) for a, b in zip(chans[:-1], chans[1:])])
        self.pool = nn.AvgPool2d(pool)                                    # angular pooling
        pooled = channels[-1] * (shape[0] // pool[0]) * (shape[1] // pool[1])
        self.fc = mlp([pooled, out_dim, out_dim])
        self.out_dim = out_dim

    def features(self, sap: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """Pre-pooling features ``(B, C, L1, L2)``; rolling the maps along L1 rolls them alike."""
        x = torch.stack([sap / self.depth_scale, mask.to(sap.dtype)], 1)   # (B, 2, L1, L2)
        return self.convs(x)

    def forward(self, sap: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        B = sap.shape[0]
        h = self.pool(self.features(sap, mask))                           # (B, C, L1/p, L2/p)
        return self.fc(h.reshape(B, -1))                                  # (B, out_dim) f_a


class BEPEncoder(nn.Module):
    """BEV elevation ``(B, M, M)`` (m) + mask -> ``f_b (B, out_dim)``: 3x3 stride-2 convs, FC."""

    def __init__(self, size: int = 41, channels: Sequence[int] = (16, 32, 32), out_dim: int = 128) -> None:
        super().__init__()
        chans = [2, *channels]
        layers: list[nn.Module] = []
        n = size
        for a, b in zip(chans[:-1], chans[1:]):
            layers += [nn.Conv2d(a, b, 3, stride=2, padding=1), nn.ReLU()]
            n = (n + 1) // 2                                              # 41 -> 21 -> 11 -> 6
        self.convs = nn.Sequential(*layers)
        self.fc = nn.Linear(channels[-1] * n * n, out_dim)
        self.out_dim = out_dim

    def forward(self, bep: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        B = bep.shape[0]
        x = torch.stack([bep, mask.to(bep.dtype)], 1)                     # (B, 2, M, M)
        return F.relu(self.fc(self.convs(x).reshape(B, -1)))              # (B, out_dim) f_b


class PointEncoder(nn.Module):
    """Scene points ``(B, N, 3)`` + mask ``(B, N)`` -> ``f_p (B, out_dim)`` (shared MLP, masked max pool).

    The point features are ``relu(W a_n + b)`` of the last hidden layer ``a_n``;
    since ``relu(· + b)`` is monotone, their max over the real points is
    ``relu(max_n W a_n + b)``: the max is taken before the bias and the ReLU,
    which then act on ``(B, W)`` instead of ``(B, N, W)``, and padded points
    enter it as ``-inf`` (a body with no point at all gets 0).

    Speed: the bodies go through the point MLP one at a time.  One body's
    ``(N, W)`` features (1.3 MB at 2 500 points) stay in the core's cache while
    the matmul writes them and the max reads them back; a batch of 8 (10 MB)
    does not, and took twice as long on one thread (bench/networks.py).
    """

    def __init__(self, widths: Sequence[int] = (64, 128), out_dim: int = 128) -> None:
        super().__init__()
        self.point_mlp = mlp([3, *widths], final_activation=True)
        self.fc = nn.Linear(widths[-1], out_dim)
        self.out_dim = out_dim

    def forward(self, points: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        *hidden, last, _ = self.point_mlp                                 # (Linear, ReLU)..., Linear, ReLU
        w = last.weight.t()                                               # (W_{L-1}, W)
        pooled = []
        for b in range(points.shape[0]):                                  # one body at a time (cache)
            h = points[b]                                                 # (N, 3)
            for layer in hidden:
                h = layer(h)                                              # (N, W_l)
            a = h @ w                                                     # (N, W) W a_n, no bias yet
            if not bool(mask[b].all()):
                a = a.masked_fill_(~mask[b, :, None], float("-inf"))      # padded points never win
            pooled.append(a.amax(0))                                      # (W,) max over real points
        h = F.relu(torch.stack(pooled) + last.bias)                       # (B, W) = max_n relu(W a_n + b)
        return F.relu(self.fc(h))                                         # (B, out_dim) f_p


class SceneEncoder(nn.Module):
    """f_s = f_p ⊕ f_a ⊕ f_b of the enabled parts, ``(B, out_dim)``."""

    def __init__(self, points: PointEncoder | None, sap: SAPEncoder | None, bep: BEPEncoder | None,
                 num_points: int = 2500) -> None:
        super().__init__()
        if points is None and sap is None and bep is None:
            raise ValueError("SceneEncoder: at least one of points, sap, bep is needed")
        self.points, self.sap, self.bep = points, sap, bep
        self.num_points = int(num_points)
        self.out_dim = sum(e.out_dim for e in (points, sap, bep) if e is not None)

    @classmethod
    def build(cls, cfg: SceneConfig) -> "SceneEncoder":
        """From a typed :class:`SceneConfig` (the switches drop parts)."""
        return cls(PointEncoder(cfg.point_widths, cfg.f_p_dim) if cfg.use_points else None,
                   SAPEncoder(cfg.sap_shape, cfg.sap_channels, cfg.sap_kernel, cfg.sap_pool,
                              cfg.sap_depth_scale, cfg.f_a_dim) if cfg.use_sap else None,
                   BEPEncoder(cfg.bep_size, cfg.bep_channels, cfg.f_b_dim) if cfg.use_bep else None,
                   cfg.num_points)

    def forward(self, x: NetInputs) -> torch.Tensor:
        parts = []
        if self.points is not None:
            if x.points is None:
                raise ValueError("SceneEncoder: f_p needs scene points; read the dataset with crop_points > 0 "
                                 "or build the encoder with use_points: false")
            n = min(self.num_points, x.points.shape[1])
            parts.append(self.points(x.points[:, :n], x.points_mask[:, :n]))     # (B, f_p) f_p
        if self.sap is not None:
            if x.sap is None:
                raise ValueError("SceneEncoder: f_a needs the SAP map; read the dataset with perception "
                                 "'stored' or 'compute', or build the encoder with use_sap: false")
            parts.append(self.sap(x.sap, x.sap_mask))                             # (B, 256) f_a
        if self.bep is not None:
            if x.bep is None:
                raise ValueError("SceneEncoder: f_b needs the BEP map; read the dataset with perception "
                                 "'stored' or 'compute', or build the encoder with use_bep: false")
            parts.append(self.bep(x.bep, x.bep_mask))                             # (B, 128) f_b
        return torch.cat(parts, -1)                                               # (B, out_dim) f_s


class StartGoalEncoder(nn.Module):
    """``f_g (B, out_dim)``: the final LSTM state over the start-goal route ``[R_0, R_g]`` (body frame)."""

    def __init__(self, out_dim: int = 256) -> None:
        super().__init__()
        self.lstm = nn.LSTM(ROUTE_FRAME_DIM, out_dim, batch_first=True)
        self.out_dim = out_dim

    def forward(self, r0: torch.Tensor, goal_t: torch.Tensor, goal_r: torch.Tensor) -> torch.Tensor:
        R0 = torch.cat([torch.zeros_like(goal_t), r0], -1)                # (B, 9) start at the origin
        Rg = torch.cat([goal_t, goal_r], -1)                              # (B, 9)
        _, (h, _) = self.lstm(torch.stack([R0, Rg], 1))                   # h (1, B, out_dim)
        return h[0]                                                       # (B, out_dim) f_g
