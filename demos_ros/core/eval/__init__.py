"""Evaluation with the paper's metrics (DEMOS §4): pure functions over arrays and a driver.

* :mod:`~demos_ros.core.eval.reconstruction` — Transl, Orient and Pose L1, MPJPE, MPVPE;
* :mod:`~demos_ros.core.eval.physical` — Contact and Non-collision (PSI), foot skating, joint step;
* :mod:`~demos_ros.core.eval.frechet` — Fréchet distance of motion and kinetic features;
* :mod:`~demos_ros.core.eval.diversity` — sampling diversity (mean pairwise distance);
* :mod:`~demos_ros.core.eval.driver` — all of them over ground truth vs predictions
  (:func:`~demos_ros.core.eval.driver.evaluate`, a typed ``EvalResult``, a markdown table);
* :mod:`~demos_ros.core.eval.baseline` — constant-velocity and static predictors;
* :mod:`~demos_ros.core.eval.nets` — trained networks as rows (checkpoint directories, scene zeroing, sampling);
* ``python -m demos_ros.core.eval baseline|nets --dataset DIR ...`` (:mod:`~demos_ros.core.eval.cli`).

Settings: ``config/eval.yaml`` (:class:`~demos_ros.core.eval.config.EvalConfig`).
"""
from demos_ros.core.eval.checks import EvalInputError
from demos_ros.core.eval.config import EvalConfig

__all__ = ["EvalConfig", "EvalInputError"]
