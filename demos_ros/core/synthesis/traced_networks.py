"""RouteNet and PoseNet of one tick as a traced, frozen TorchScript graph (``synthesis.loop.net_fast_path``).

    tick = TracedTick(nets.route, nets.pose)
    t_hat, r_hat, out = tick(x, generator)      # = route.encode / decode + pose.sample(x, ..., generator)
    t_hat, r_hat, out = tick(x, generator, max_len)   # the route limited to max_len (B,) m (route_length.py)

The same operators as the eager modules, run without Python between them: the
outputs equal eager's (tested), z^p is drawn from ``generator`` exactly as
:meth:`~demos_ros.core.nets.posenet.PoseNet.sample` draws it, so a seeded run
gives the same motion either way.  One graph per input shape (batch size), traced
on its first call (about a second, once); inputs the trace cannot stand for --
a missing map or point crop, or padded points (the point encoder branches on the
mask) -- run the eager modules.
"""
from __future__ import annotations

import warnings
from typing import Optional

import torch
from torch import nn

from demos_ros.core.nets.inputs import NetInputs
from demos_ros.core.nets.posenet import PoseNet, PoseOutput
from demos_ros.core.nets.routenet import RouteNet
from demos_ros.core.synthesis.route_length import limit_route_length

__all__ = ["TickModule", "TracedTick"]

#: the NetInputs fields the traced tick reads, in its argument order
INPUTS = ("r0", "betas", "start_pose", "phase0", "goal_t", "goal_r", "sap", "sap_mask", "bep", "bep_mask",
          "points", "points_mask")


class TickModule(nn.Module):
    """One tick on plain tensors (what tracing needs): z^p is an input."""

    def __init__(self, route: RouteNet, pose: PoseNet) -> None:
        super().__init__()
        self.route, self.pose = route, pose

    def forward(self, r0, betas, start_pose, phase0, goal_t, goal_r, sap, sap_mask, bep, bep_mask, points,
                points_mask, z, max_len):
        x = NetInputs(r0=r0, betas=betas, start_pose=start_pose, phase0=phase0, goal_t=goal_t, goal_r=goal_r,
                      sap=sap, sap_mask=sap_mask, bep=bep, bep_mask=bep_mask, points=points,
                      points_mask=points_mask)
        c = self.route.encode(x)
        t, r = self.route.decode(c)                                              # (B, K, 3), (B, K, 6)
        t = limit_route_length(t, max_len)                                       # (B,) m, inf: no limit
        out = self.pose.decode(x, c, self.pose.condition(c, t, r), z, t, r)
        return t, r, out.pose, out.state_logits, out.state_prob, out.omega, out.phase


class TracedTick:
    """RouteNet + PoseNet of a tick, traced and frozen per input shape; eager where a trace cannot stand."""

    def __init__(self, route: RouteNet, pose: PoseNet) -> None:
        self.route, self.pose = route, pose
        self._module = TickModule(route, pose).eval()
        self._graphs: dict[tuple, torch.jit.ScriptModule] = {}
        self._dtype = next(pose.parameters()).dtype

    def eager(self, x: NetInputs, generator: Optional[torch.Generator] = None,
              max_len: Optional[torch.Tensor] = None) -> tuple[torch.Tensor, torch.Tensor, PoseOutput]:
        """The eager tick: ``route.encode``, ``route.decode``, the route limited to ``max_len (B,)`` m
        (:func:`~demos_ros.core.synthesis.route_length.limit_route_length`; None: as decoded), ``pose.sample``."""
        cond = self.route.encode(x)
        t_hat, r_hat = self.route.decode(cond)                                   # (B, K, 3), (B, K, 6)
        t_hat = limit_route_length(t_hat, max_len)
        return t_hat, r_hat, self.pose.sample(x, cond, t_hat, r_hat, generator)

    @torch.no_grad()
    def __call__(self, x: NetInputs, generator: Optional[torch.Generator] = None,
                 max_len: Optional[torch.Tensor] = None) -> tuple[torch.Tensor, torch.Tensor, PoseOutput]:
        """(t̂ (B, K, 3), r̂ (B, K, 6), PoseOutput) in the body frame, as :meth:`eager` gives them."""
        args = tuple(getattr(x, n) for n in INPUTS)
        if any(a is None for a in args) or not bool(x.points_mask.all()):
            return self.eager(x, generator, max_len)
        B = args[0].shape[0]
        z = torch.randn(B, self.pose.latent_dim, generator=generator, dtype=self._dtype)   # (B, Z) z^p
        lim = torch.full((B,), float("inf"), dtype=self._dtype) if max_len is None else max_len.to(self._dtype)
        key = tuple(tuple(a.shape) for a in args)
        graph = self._graphs.get(key)
        if graph is None:
            graph = self._graphs[key] = self._trace(args + (z, lim))
        t, r, pose, logits, prob, omega, phase = graph(*args, z, lim)
        return t, r, PoseOutput(pose, logits, prob, omega, phase)

    def _trace(self, args: tuple) -> torch.jit.ScriptModule:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")                   # TracerWarning: the mask branch is checked above
            graph = torch.jit.freeze(torch.jit.trace(self._module, args, check_trace=False))
            for _ in range(2):                                # the profiling executor optimises on early calls
                graph(*args)
        return graph
