"""Furniture and street props as primitives in an object's local frame.

Each builder returns ``(size, parts, seat_height)`` where ``parts`` is a
list of ``(shape, local_center, size)`` with local +x the object's front and
z = 0 its base; ``place`` turns them into a world :class:`SceneObject`.
Dimensions follow common furniture and ergonomics figures (seat heights
0.38-0.48 m, beds 0.45-0.60 m, tables 0.72-0.78 m).
"""
from __future__ import annotations

import numpy as np

from demos_ros.core.world.scene import Primitive, SceneObject

Part = tuple[str, tuple[float, float, float], tuple[float, float, float]]


def place(obj_id: int, kind: str, xy, yaw: float, size, parts: list[Part],
          seat_height: float | None = None, z0: float = 0.0) -> SceneObject:
    """World object from local parts, at floor position ``xy`` turned by ``yaw``."""
    c, s = np.cos(yaw), np.sin(yaw)
    prims = []
    for shape, (lx, ly, lz), psize in parts:
        wx = xy[0] + c * lx - s * ly
        wy = xy[1] + s * lx + c * ly
        prims.append(Primitive(shape, (float(wx), float(wy), float(z0 + lz)), tuple(float(v) for v in psize),
                               float(yaw)))
    return SceneObject(obj_id, kind, (float(xy[0]), float(xy[1]), float(z0)), float(yaw),
                       tuple(float(v) for v in size), tuple(prims),
                       None if seat_height is None else float(seat_height + z0))


def _legs(d: float, w: float, h: float, t: float, inset: float) -> list[Part]:
    out = []
    for sx in (-1, 1):
        for sy in (-1, 1):
            out.append(("box", (sx * (d / 2 - inset - t / 2), sy * (w / 2 - inset - t / 2), h / 2), (t, t, h)))
    return out


def chair(rng: np.random.Generator):
    h = rng.uniform(0.42, 0.48)          # seat height
    d = rng.uniform(0.42, 0.50)
    w = rng.uniform(0.42, 0.50)
    th, back_h, back_t = 0.05, rng.uniform(0.38, 0.48), 0.05
    parts = _legs(d, w, h - th, 0.04, 0.02)
    parts.append(("box", (0.0, 0.0, h - th / 2), (d, w, th)))
    parts.append(("box", (-d / 2 + back_t / 2, 0.0, h + back_h / 2), (back_t, w, back_h)))
    return (d, w, h + back_h), parts, h


def table(rng: np.random.Generator):
    h = rng.uniform(0.72, 0.78)
    d = rng.uniform(0.8, 1.1)
    w = rng.uniform(1.1, 1.8)
    th = 0.04
    parts = _legs(d, w, h - th, 0.06, 0.05)
    parts.append(("box", (0.0, 0.0, h - th / 2), (d, w, th)))
    return (d, w, h), parts, None


def sofa(rng: np.random.Generator):
    h = rng.uniform(0.38, 0.45)
    d = rng.uniform(0.85, 0.95)
    w = rng.uniform(1.6, 2.2)
    back_t, back_h, arm_w, arm_h = 0.2, rng.uniform(0.35, 0.45), 0.2, rng.uniform(0.18, 0.25)
    inner = w - 2 * arm_w
    parts: list[Part] = [
        ("box", (back_t / 2, 0.0, h / 2), (d - back_t, inner, h)),                      # seat block
        ("box", (-d / 2 + back_t / 2, 0.0, (h + back_h) / 2), (back_t, w, h + back_h)),  # backrest
    ]
    for sy in (-1, 1):
        parts.append(("box", (back_t / 2, sy * (w / 2 - arm_w / 2), (h + arm_h) / 2), (d - back_t, arm_w, h + arm_h)))
    return (d, w, h + back_h), parts, h


def bench(rng: np.random.Generator):
    h = rng.uniform(0.42, 0.47)
    d = rng.uniform(0.45, 0.55)
    w = rng.uniform(1.4, 2.0)
    th, back_h = 0.06, 0.4
    parts = _legs(d, w, h - th, 0.06, 0.05)
    parts.append(("box", (0.0, 0.0, h - th / 2), (d, w, th)))
    parts.append(("box", (-d / 2 + 0.03, 0.0, h + back_h / 2), (0.06, w, back_h)))
    return (d, w, h + back_h), parts, h


def bed(rng: np.random.Generator):
    h = rng.uniform(0.45, 0.60)          # mattress top
    length = rng.uniform(1.95, 2.1)
    width = float(rng.choice([0.9, 1.4, 1.6, 1.8]))
    head_t, head_h = 0.06, rng.uniform(0.4, 0.6)
    parts: list[Part] = [
        ("box", (head_t / 2, 0.0, h / 2), (length - head_t, width, h)),                           # base + mattress
        ("box", (-length / 2 + head_t / 2, 0.0, (h + head_h) / 2), (head_t, width, h + head_h)),  # headboard
    ]
    return (length, width, h + head_h), parts, h


def shelf(rng: np.random.Generator):
    d = rng.uniform(0.3, 0.45)
    w = rng.uniform(0.8, 1.6)
    h = rng.uniform(1.6, 2.1)
    return (d, w, h), [("box", (0.0, 0.0, h / 2), (d, w, h))], None


def column(rng: np.random.Generator, height: float):
    a = rng.uniform(0.3, 0.5)
    shape = "cylinder" if rng.random() < 0.5 else "box"
    return (a, a, height), [(shape, (0.0, 0.0, height / 2), (a, a, height))], None


def platform(rng: np.random.Generator):
    """A raised platform (two steps up) with one step in front; returns both parts' specs."""
    d = rng.uniform(1.4, 2.2)
    w = rng.uniform(1.6, 2.8)
    h = rng.uniform(0.26, 0.36)
    step_d, step_w = 0.35, min(1.2, w)
    return (d, w, h), (step_d, step_w, h / 2)


def car(rng: np.random.Generator):
    length = rng.uniform(4.0, 4.7)
    width = rng.uniform(1.7, 1.9)
    body_lo, body_hi = 0.3, rng.uniform(0.9, 1.0)
    roof = rng.uniform(1.4, 1.55)
    parts: list[Part] = [
        ("box", (0.0, 0.0, (body_lo + body_hi) / 2), (length, width, body_hi - body_lo)),
        ("box", (-0.05 * length, 0.0, (body_hi + roof) / 2), (0.55 * length, width - 0.15, roof - body_hi)),
    ]
    for sx in (-1, 1):
        for sy in (-1, 1):
            parts.append(("box", (sx * 0.32 * length, sy * (width / 2 - 0.12), 0.31), (0.62, 0.22, 0.62)))
    return (length, width, roof), parts, None


def forklift_parts():
    """Forklift-sized shape (local +x = driving direction): body, mast, forks, overhead guard."""
    parts: list[Part] = [
        ("box", (-0.2, 0.0, 0.55), (1.8, 1.1, 0.9)),        # body and counterweight
        ("box", (0.78, 0.0, 1.1), (0.12, 0.9, 2.0)),        # mast
        ("box", (1.35, 0.3, 0.08), (1.0, 0.12, 0.05)),      # forks
        ("box", (1.35, -0.3, 0.08), (1.0, 0.12, 0.05)),
        ("box", (-0.3, 0.0, 2.05), (1.2, 1.05, 0.06)),      # overhead guard
    ]
    return (2.9, 1.1, 2.1), parts


def car_parts_fixed():
    """A mid-size car of fixed dimensions for moving traffic."""
    return car(np.random.default_rng(0))[:2]
