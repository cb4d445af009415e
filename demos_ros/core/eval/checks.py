"""Input checks shared by the metric functions: one error type that names the argument."""
from __future__ import annotations

from typing import Optional, Sequence

import numpy as np


class EvalInputError(ValueError):
    """Arrays handed to a metric have wrong or mismatched shapes or non-finite values (the message names them)."""


def as_array(name: str, x, ndim: int, tail: Optional[Sequence[Optional[int]]] = None) -> np.ndarray:
    """``x`` as a float64 array with ``ndim`` axes whose last axes match ``tail`` (None = any size)."""
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != ndim:
        raise EvalInputError(f"{name}: expected {ndim} axes, got shape {a.shape}")
    if tail is not None:
        got = a.shape[ndim - len(tail):]
        if any(want is not None and want != g for want, g in zip(tail, got)):
            want_s = "(" + ", ".join("…" if w is None else str(w) for w in tail) + ")"
            raise EvalInputError(f"{name}: expected trailing axes {want_s}, got shape {a.shape}")
    if not np.isfinite(a).all():
        raise EvalInputError(f"{name}: holds NaN or inf")
    return a


def as_pair(name: str, pred, gt, ndim: int, tail: Optional[Sequence[Optional[int]]] = None
            ) -> tuple[np.ndarray, np.ndarray]:
    """Prediction and ground truth of metric ``name``, checked to have the same shape."""
    p = as_array(f"{name}: prediction", pred, ndim, tail)
    g = as_array(f"{name}: ground truth", gt, ndim, tail)
    if p.shape != g.shape:
        raise EvalInputError(f"{name}: prediction {p.shape} and ground truth {g.shape} differ in shape")
    return p, g
