"""Floor grounding of stance feet (`demos_ros.core.synthesis.grounding`)."""
import numpy as np

from demos_ros.core.body.joints import JOINT_INDEX
from demos_ros.core.constants import AnchorState
from demos_ros.core.synthesis.elevation_graph import ElevationGraph
from demos_ros.core.synthesis.grounding import floor_offset, upright_rotation
from synthesis_scenes import furnished_cloud

FEET = [JOINT_INDEX[n] for n in ("left_ankle", "left_foot", "right_ankle", "right_foot")]


def _graph():
    return ElevationGraph.build(furnished_cloud(), (0.0, 0.0), 0.0)


def _joints(foot_z_left, foot_z_right, x=-1.5, y=0.0):
    j = np.zeros((1, 55, 3))
    j[0, :, :2] = (x, y)
    j[0, :, 2] = 1.0
    j[0, FEET[:2], 2] = foot_z_left
    j[0, FEET[2:], 2] = foot_z_right
    return j


def test_floating_stance_feet_are_pulled_down_by_kappa_of_the_gap():
    g = _graph()
    idle = floor_offset(_joints(0.30, 0.30), np.array([AnchorState.IDLE]), np.zeros(1), g, np.array([0.08]), 0.6)
    assert np.allclose(idle[0, :2], 0) and np.isclose(idle[0, 2], 0.6 * (0.08 - 0.30), atol=0.01)
    # walking with the left foot in stance: only that foot counts, the swing foot may be high
    walk = floor_offset(_joints(0.08, 0.40), np.array([AnchorState.LOCOMOTION]), np.array([0.2]), g,
                        np.array([0.08]), 0.6)
    assert abs(walk[0, 2]) < 0.01


def test_nothing_moves_while_sitting_or_off_the_graph():
    g = _graph()
    sit = floor_offset(_joints(0.5, 0.5), np.array([AnchorState.SITTING]), np.zeros(1), g, np.array([0.08]), 0.6)
    off = floor_offset(_joints(0.5, 0.5, x=40.0), np.array([AnchorState.IDLE]), np.zeros(1), g, np.array([0.08]), 0.6)
    assert np.allclose(sit, 0) and np.allclose(off, 0)


def test_a_tilted_walker_is_turned_towards_upright_and_a_sitter_is_left_alone():
    from demos_ros.core import rotations
    tilt = rotations.axis_angle_to_matrix(np.array([[0.0, 0.4, 0.0]]))            # 0.4 rad forward lean
    r6 = rotations.matrix_to_rot6d(tilt)
    Q = upright_rotation(r6, np.array([AnchorState.LOCOMOTION]), 0.5)
    up = (Q @ tilt)[0, :, 2]
    assert np.isclose(np.arccos(up[2]), 0.2, atol=1e-6)                           # half the lean taken out
    assert np.allclose(upright_rotation(r6, np.array([AnchorState.SITTING]), 0.5), np.eye(3))
    assert np.allclose(upright_rotation(rotations.matrix_to_rot6d(np.eye(3)[None]), np.array([0]), 0.5), np.eye(3))


def test_a_surface_far_above_or_below_the_feet_is_not_their_floor():
    g = _graph()
    # a table top's height under the feet (1 m above them) and a drop far below: no pull either way
    far_above = floor_offset(_joints(-0.9, -0.9), np.array([AnchorState.IDLE]), np.zeros(1), g, np.array([0.08]), 0.6)
    far_below = floor_offset(_joints(0.9, 0.9), np.array([AnchorState.IDLE]), np.zeros(1), g, np.array([0.08]), 0.6)
    near = floor_offset(_joints(0.2, 0.2), np.array([AnchorState.IDLE]), np.zeros(1), g, np.array([0.08]), 0.6,
                        max_gap=0.25)
    assert np.allclose(far_above, 0) and np.allclose(far_below, 0)
    assert np.isclose(near[0, 2], 0.6 * (0.08 - 0.2), atol=0.01)
