"""A*-guided route correction: velocity spectra blended below the cut-off, route turned by M_rot (§3.4)."""
import dataclasses

import numpy as np
import pytest

from demos_ros.core.constants import FPS
from demos_ros.core.rotations import body_heading, rot6d_to_matrix
from demos_ros.core.synthesis.latent import LatentError
from demos_ros.core.synthesis.route_correction import (
    RouteCorrectionConfig,
    correct_route,
    desired_trajectory,
    lowpass,
    path_trajectory,
)

from synthesis_motions import walk

STEP = 1.2 / FPS                                  # m per frame of the test walks


def _start(m):
    """T̈_{T−1}[0]: one step behind the execution frame of a straight walk."""
    return m.t[:, 0] - (m.t[:, 1] - m.t[:, 0])


def _heading_at(m, frame):
    d = m.t[:, frame, :2] - m.t[:, 0, :2]
    return np.arctan2(d[:, 1], d[:, 0])


def test_lowpass_keeps_the_bins_up_to_the_cutoff():
    l = lowpass(60, 0.5)                          # bins 0, 0.5, 1.0 ... Hz for 2 s at 30 Hz
    np.testing.assert_array_equal(l[:4], [1, 1, 0, 0])
    assert l.sum() == 2
    assert lowpass(60, 1.0).sum() == 3


def test_a_route_on_its_path_is_left_alone():
    m = walk(B=2, yaw=[0.0, 0.7])
    paths = [np.stack([m.t[b, 0, :2] + s * np.array([np.cos(y), np.sin(y)]) for s in (0.0, 1.0, 5.0)])
             for b, y in enumerate([0.0, 0.7])]
    out, angle = correct_route(m, paths, start=_start(m))
    np.testing.assert_allclose(angle, 0.0, atol=1e-9)
    np.testing.assert_allclose(out.t, m.t, atol=1e-9)


def test_a_curved_route_on_its_path_is_left_alone():
    # the route curves; the path runs through the route's own points, so T* = T̈ and T̄ = T̈
    m = walk(B=1)
    k = np.arange(60)
    t = m.t.copy()
    t[0, :, 0] = 2.0 * np.sin(k / 40.0)
    t[0, :, 1] = 2.0 * (1.0 - np.cos(k / 40.0))
    m = dataclasses.replace(m, t=t)
    start = t[:, 0] - (t[:, 1] - t[:, 0])
    path = np.concatenate([start[:, :2], t[0, :, :2], t[0, -1:, :2] + [[0.0, 1.0]]])
    out, angle = correct_route(m, [path], start=start)
    np.testing.assert_allclose(angle, 0.0, atol=1e-9)
    np.testing.assert_allclose(out.t, m.t, atol=1e-9)


def test_a_route_turns_towards_a_bending_path():
    # body 0: the path bends left after 0.5 m; body 1: it bends right; body 2: straight left (90 deg)
    m = walk(B=3)
    p0 = m.t[0, 0, :2]
    bend_left = p0 + np.array([[0.0, 0.0], [0.5, 0.0], [0.5, 3.0]])
    bend_right = bend_left * [1.0, -1.0] + [0.0, 2.0 * p0[1]]
    left = p0 + np.array([[0.0, 0.0], [0.0, 3.0]])
    out, angle = correct_route(m, [bend_left, bend_right, left], start=_start(m))
    assert 0.05 < angle[0] < np.pi / 2 - 0.05             # between the route (0) and the path's bend (90 deg)
    np.testing.assert_allclose(angle[1], -angle[0], atol=1e-9)
    np.testing.assert_allclose(angle[2], np.pi / 2, atol=1e-6)
    heading = _heading_at(out, 15)
    np.testing.assert_allclose(heading, angle, atol=1e-9)  # the route heads the new way ...
    np.testing.assert_allclose(body_heading(rot6d_to_matrix(out.r6[:, 0])), angle, atol=1e-9)  # ... and faces it
    np.testing.assert_allclose(out.t[:, 0], m.t[:, 0])     # the execution frame does not move
    np.testing.assert_allclose(out.t[..., 2], m.t[..., 2])  # heights unchanged
    np.testing.assert_allclose(np.linalg.norm(np.diff(out.t, axis=1), axis=-1),
                               np.linalg.norm(np.diff(m.t, axis=1), axis=-1))   # a rigid turn


def test_desired_trajectory_ends_where_the_path_trajectory_does():
    rng = np.random.default_rng(0)
    route = np.cumsum(rng.normal(scale=0.04, size=(2, 60, 2)), axis=1)
    start = np.zeros((2, 2))
    target = np.concatenate([np.zeros((2, 1, 2)), np.cumsum(rng.normal(scale=0.04, size=(2, 60, 2)), axis=1)], axis=1)
    desired = desired_trajectory(route, start, target, 0.5)
    np.testing.assert_allclose(desired[:, -1], target[:, -1], atol=1e-12)   # the 0 Hz bin is the path's
    np.testing.assert_allclose(desired_trajectory(route, start, target, -1.0), route, atol=1e-12)


def test_path_trajectory_has_the_route_steps_and_stops_at_the_end():
    pts = np.array([[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [1.0, 1.0]]])      # 2 m, padded
    cum = np.array([[0.0, 1.0, 2.0, 2.0]])
    T = path_trajectory(pts, cum, np.full((1, 60), 0.05))
    np.testing.assert_allclose(T[0, [0, 10, 20, 30, 40, 60]], [[0, 0], [0.5, 0], [1, 0], [1, 0.5], [1, 1], [1, 1]],
                               atol=1e-12)


def test_bodies_without_a_path_or_standing_still_are_untouched():
    m = walk(B=4, yaw=[0.0, 0.0, 0.0, 0.0])
    still = m.t.copy()
    still[2] = still[2, :1]                                   # body 2 stands still
    m = dataclasses.replace(m, t=still)
    left = lambda b: m.t[b, 0, :2] + np.array([[0.0, 0.0], [0.0, 3.0]])
    short = m.t[3, 0, :2] + np.array([[0.0, 0.0], [0.0, 0.3]])             # shorter than the 2.4 m route
    out, angle = correct_route(m, [None, left(1), left(2), short], start=_start(m))
    for f in ("t", "r6"):
        np.testing.assert_array_equal(getattr(out, f)[[0, 2]], getattr(m, f)[[0, 2]])
    assert angle[0] == 0.0 and angle[2] == 0.0
    np.testing.assert_allclose(angle[1], np.pi / 2, atol=1e-6)
    assert 0.0 < angle[3] <= np.pi / 2 + 1e-6                 # a short path still points the way
    out0, angle0 = correct_route(m, [None] * 4)
    assert out0 is m and np.all(angle0 == 0.0)


def test_bad_inputs_are_refused():
    m = walk(B=2)
    with pytest.raises(LatentError, match="one path"):
        correct_route(m, [None])
    with pytest.raises(LatentError, match="polyline"):
        correct_route(m, [np.zeros(4), None])
    with pytest.raises(LatentError, match="start"):
        correct_route(m, [None, None], start=np.zeros((3, 2)))
    with pytest.raises(LatentError, match="m = 60"):
        correct_route(m, [None, None], RouteCorrectionConfig(m=60))
    with pytest.raises(ValueError, match="m must"):
        RouteCorrectionConfig(m=0)


def test_max_turn_caps_the_turn_per_tick_and_keeps_its_sign():
    m = walk(B=2)
    p0 = m.t[0, 0, :2]
    left, right = p0 + np.array([[0.0, 0.0], [0.0, 3.0]]), p0 + np.array([[0.0, 0.0], [0.0, -3.0]])
    cfg = RouteCorrectionConfig(max_turn=0.05)
    out, angle = correct_route(m, [left, right], cfg, start=_start(m))
    np.testing.assert_allclose(angle, [0.05, -0.05], atol=1e-12)              # 90 deg asked, 0.05 rad given
    np.testing.assert_allclose(body_heading(rot6d_to_matrix(out.r6[:, 0])), angle, atol=1e-9)
    with pytest.raises(ValueError, match="max_turn"):
        RouteCorrectionConfig(max_turn=0.0)
