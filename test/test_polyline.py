"""Arc-length arithmetic on polylines: lengths, points, tangents, resampling."""
import numpy as np
import pytest

from demos_ros.core import polyline as pl

L_PATH = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]])     # 3 m east, then 4 m north


def test_arc_lengths_accumulate_segment_lengths():
    np.testing.assert_allclose(pl.arc_lengths(L_PATH), [0.0, 3.0, 7.0])
    np.testing.assert_allclose(pl.arc_lengths(np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 2.0]])), [0.0, 3.0])


def test_point_at_walks_the_corner_and_clamps_to_the_ends():
    p = pl.point_at(L_PATH, [0.0, 1.5, 3.0, 5.0, 7.0, -2.0, 99.0])
    np.testing.assert_allclose(p, [[0, 0], [1.5, 0], [3, 0], [3, 2], [3, 4], [0, 0], [3, 4]])
    assert pl.point_at(L_PATH, 5.0).shape == (1, 2)                       # a scalar distance


def test_point_at_skips_repeated_points():
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [1.0, 2.0]])
    np.testing.assert_allclose(pl.point_at(pts, [0.5, 1.0, 2.0]), [[0.5, 0], [1, 0], [1, 1]])
    np.testing.assert_allclose(pl.tangent_at(pts, [0.5, 2.0]), [[1, 0], [0, 1]])


def test_locate_and_tangent_name_the_segment():
    i, f = pl.locate(pl.arc_lengths(L_PATH), [1.5, 3.0, 5.0, 7.0])
    np.testing.assert_array_equal(i, [0, 1, 1, 1])
    np.testing.assert_allclose(f, [0.5, 0.0, 0.5, 1.0])
    np.testing.assert_allclose(pl.tangent_at(L_PATH, [1.0, 6.0, 99.0]), [[1, 0], [0, 1], [0, 1]])


def test_resample_keeps_the_ends_and_the_spacing():
    q = pl.resample(L_PATH, 0.3)
    np.testing.assert_allclose(q[[0, -1]], L_PATH[[0, -1]])
    steps = pl.arc_lengths(q)
    assert len(q) == int(np.ceil(7.0 / 0.3)) + 1
    np.testing.assert_allclose(np.diff(steps).max(), 7.0 / (len(q) - 1))  # equal steps of <= spacing
    assert 7.0 / (len(q) - 1) <= 0.3
    np.testing.assert_allclose(steps[-1], 7.0, atol=0.1)                  # the corner is cut by < spacing
    assert pl.resample(np.array([[1.0, 1.0], [1.0, 1.0]]), 0.1).shape == (1, 2)
    assert len(pl.resample(L_PATH, 100.0)) == 2
    with pytest.raises(ValueError, match="spacing"):
        pl.resample(L_PATH, 0.0)


def test_resample_is_np_interp_per_coordinate():
    # the planner's paths (and through them the dataset) depend on this exact rounding
    rng = np.random.default_rng(0)
    pts = np.cumsum(rng.normal(size=(20, 2)), axis=0)
    s = pl.arc_lengths(pts)
    t = np.linspace(0.0, s[-1], int(np.ceil(s[-1] / 0.1)) + 1)
    expected = np.stack([np.interp(t, s, pts[:, 0]), np.interp(t, s, pts[:, 1])], axis=1)
    np.testing.assert_array_equal(pl.resample(pts, 0.1), expected)
