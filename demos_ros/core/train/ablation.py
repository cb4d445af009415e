"""The paper's ablation rows (§4.4, Table "ablation") as changes to a :class:`NetsConfig`.

Each row adds one component to the one above it; the last is the full model::

    backbone   same structures, no state/phase supervision (λ6 = λ7 = 0), scene feature f_p only
    abs        + Anchor-Based State and phase supervision (λ6, λ7 as configured)
    sap        + spherical angular perception f_a
    bep        + BEV elevation perception f_b  (= the configured model)

    cfg = ablation_config(NetsConfig.from_config(), "abs")

``python -m demos_ros.core.train all --variant NAME`` trains a row; the
checkpoints store the changed config, so evaluation needs nothing else.
"""
from __future__ import annotations

import dataclasses

from demos_ros.core.nets.config import NetsConfig

__all__ = ["VARIANTS", "ablation_config"]

#: Row name -> (label in the table, (use_sap, use_bep, state/phase supervision)).
VARIANTS: dict[str, tuple[str, tuple[bool, bool, bool]]] = {
    "backbone": ("Backbone", (False, False, False)),
    "abs": ("+ABS", (False, False, True)),
    "sap": ("+SAP", (True, False, True)),
    "bep": ("+BEP", (True, True, True)),
}


def ablation_config(cfg: NetsConfig, variant: str) -> NetsConfig:
    """``cfg`` changed to the ablation row ``variant`` (one of :data:`VARIANTS`).

    The point MLP stays on in every row (the Backbone's PointNet scene feature);
    without state/phase supervision PoseNet keeps its state and phase heads
    (the mixture's gate still reads ŝ) but L_state and L_phase weigh 0.
    """
    if variant not in VARIANTS:
        raise ValueError(f"unknown ablation variant {variant!r}; one of {sorted(VARIANTS)}")
    use_sap, use_bep, supervised = VARIANTS[variant][1]
    scene = dataclasses.replace(cfg.scene, use_points=True, use_sap=use_sap, use_bep=use_bep)
    lambdas = cfg.loss.lambdas if supervised else (*cfg.loss.lambdas[:5], 0.0, 0.0)
    return dataclasses.replace(cfg, scene=scene, loss=dataclasses.replace(cfg.loss, lambdas=lambdas))
