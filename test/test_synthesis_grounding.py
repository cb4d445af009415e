"""Floor grounding of stance feet (`demos_ros.core.synthesis.grounding`)."""
import numpy as np

from demos_ros.core.body.joints import JOINT_INDEX
from demos_ros.core.constants import AnchorState
from demos_ros.core.synthesis.elevation_graph import ElevationGraph
from demos_ros.core.synthesis.grounding import floor_offset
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
