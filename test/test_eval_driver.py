"""The evaluation driver on real (stand-in) bodies, its table, and the baseline command on a generated dataset."""
import json

import numpy as np
import pytest
import torch

from demos_ros.core import rotations
from demos_ros.core.body.model import BodyModel
from demos_ros.core.constants import BODY_POSE_DIM, NUM_BETAS, NUM_BODY_JOINTS, NUM_HAND_PCA
from demos_ros.core.eval.checks import EvalInputError
from demos_ros.core.eval.config import EvalConfig
from demos_ros.core.eval.driver import (EvalAccumulator, MotionArrays, StartBodies, evaluate, evaluate_batch,
                                        evaluate_diversity, format_table, motion_bodies)

torch.set_num_threads(1)
B, K = 2, 6


@pytest.fixture(scope="module")
def model():
    return BodyModel.from_config()


def floor(p):
    return p[:, 2].copy()                                               # signed distance to z = 0


def walk(model, lift=0.0, seed=0):
    """B bodies walking 1 cm/frame along x, feet on the floor (raised by ``lift`` m), with their arrays."""
    rng = np.random.default_rng(seed)
    h = float(model.rest_pelvis_height())
    t = np.zeros((B, K, 3))
    t[..., 0] = 0.01 * np.arange(K)
    t[..., 2] = h + lift
    r6 = np.broadcast_to(rotations.matrix_to_rot6d(np.eye(3)), (B, K, 6)).copy()
    pose = np.zeros((B, K, NUM_BODY_JOINTS, 3))
    pose[:, :, 15] = rng.normal(scale=0.1, size=(B, 1, 3))              # a little head turn
    hand = np.zeros((B, K, 2, NUM_HAND_PCA))
    betas = np.zeros((B, NUM_BETAS))
    bodies = motion_bodies(model, t, r6, betas, pose, hand, chunk=5)
    arr = MotionArrays(t=t, r6=r6, pose=pose.reshape(B, K, BODY_POSE_DIM), joints=bodies["joints"],
                       vertices=bodies["vertices"], pose_space="axis-angle")
    start = StartBodies(t0=t[:, 0] - [0.01, 0, 0], r0=r6[:, 0], joints0=bodies["joints"][:, 0] - [0.01, 0, 0])
    return arr, start


def test_ground_truth_against_itself_has_no_error_and_its_own_physical_scores(model):
    gt, start = walk(model)
    assert gt.joints.shape == (B, K, 55, 3) and gt.vertices.shape == (B, K, model.num_vertices, 3)
    res = evaluate(gt, gt, start, EvalConfig(), floor)
    assert (res.samples, res.bodies) == (B, B * K)
    for v in (res.transl_l1_m, res.orient_l1, res.pose_l1, res.mpjpe_mm, res.mpjpe_root_mm, res.mpvpe_mm):
        assert v == pytest.approx(0.0, abs=1e-9)
    assert res.fd_motion == pytest.approx(0.0, abs=1e-6) and res.fd_kinetic == pytest.approx(0.0, abs=1e-6)
    assert res.contact == 1.0                                           # soles on the floor
    assert res.non_collision > 0.99
    # both feet planted, the body slides 1 cm/frame: skating 1 cm/frame (the foot joints move with the pelvis)
    assert res.skating_p50_m == pytest.approx(0.01, abs=1e-5) and res.skating_p95_m == pytest.approx(0.01, abs=1e-5)
    assert res.joint_step_max_m == pytest.approx(0.01, abs=1e-5)


def test_a_body_floating_5cm_is_collision_free_and_in_contact_only_with_a_larger_tolerance(model):
    gt, start = walk(model)
    up, _ = walk(model, lift=0.05)
    res = evaluate(gt, up, start, EvalConfig(contact_tolerance=0.02), floor)
    assert res.non_collision == 1.0 and res.contact == 0.0
    assert evaluate(gt, up, start, EvalConfig(contact_tolerance=0.06), floor).contact == 1.0
    assert res.mpjpe_mm == pytest.approx(50.0, abs=1e-3)               # global: the 5 cm lift
    assert res.mpvpe_mm == pytest.approx(50.0, abs=1e-3)
    assert res.mpjpe_root_mm == pytest.approx(0.0, abs=1e-3)           # root-relative: the same pose
    assert res.transl_l1_m == pytest.approx(0.05 / 3)                  # per axis
    assert np.isnan(res.skating_p50_m) and res.skating_pairs == 0      # feet 7.4 cm up: no foot contact
    assert evaluate(gt, walk(model, lift=-0.05)[0], start, EvalConfig(), floor).non_collision < 0.99


def test_mismatched_batches_raise_clear_errors(model):
    gt, start = walk(model)
    with pytest.raises(EvalInputError, match=r"MotionArrays.r6: expected \(B, K, 6\)"):
        MotionArrays(t=gt.t, r6=gt.r6[:, :3], pose=gt.pose, joints=gt.joints)
    with pytest.raises(EvalInputError, match="joints"):
        MotionArrays(t=gt.t, r6=gt.r6, pose=gt.pose, joints=gt.joints[..., :22, :])
    short = MotionArrays(t=gt.t[:, :4], r6=gt.r6[:, :4], pose=gt.pose[:, :4], joints=gt.joints[:, :4],
                         pose_space="axis-angle")
    with pytest.raises(EvalInputError, match=r"\(B, K\)"):
        evaluate_batch(gt, short, start)
    other = MotionArrays(t=gt.t, r6=gt.r6, pose=np.zeros((B, K, 32)), joints=gt.joints)
    with pytest.raises(EvalInputError, match="pose spaces differ"):
        evaluate_batch(gt, other, start)
    with pytest.raises(EvalInputError, match="no batch"):
        EvalAccumulator().result()


def test_accumulating_batches_equals_one_batch(model):
    gt, start = walk(model)
    pred, _ = walk(model, lift=0.02, seed=1)
    whole = evaluate(gt, pred, start, EvalConfig(), floor)
    acc = EvalAccumulator(EvalConfig())
    for i in range(B):
        s = slice(i, i + 1)
        part = lambda m: MotionArrays(t=m.t[s], r6=m.r6[s], pose=m.pose[s], joints=m.joints[s],  # noqa: E731
                                      vertices=m.vertices[s], pose_space=m.pose_space)
        acc.add(evaluate_batch(part(gt), part(pred), StartBodies(start.t0[s], start.r0[s], start.joints0[s]),
                               EvalConfig(), [floor]))
    split = acc.result()
    for name in ("transl_l1_m", "pose_l1", "mpjpe_mm", "mpvpe_mm", "contact", "non_collision", "fd_motion",
                 "joint_step_max_m"):
        assert getattr(split, name) == pytest.approx(getattr(whole, name), rel=1e-9, abs=1e-12), name


def test_table_has_the_papers_columns_in_order_and_marks_axis_angle_pose(model):
    gt, start = walk(model)
    res = evaluate(gt, gt, start, EvalConfig(), floor)
    div = evaluate_diversity(goal_samples=np.zeros((3, 4, 3)))
    table = format_table([("P-GT", res), ("with diversity", type(res)(**{**res.__dict__, "diversity": div}))])
    head = [c.strip() for c in table.splitlines()[0].strip("|").split("|")]
    assert [h.split(" (")[0] for h in head[:8]] == ["Methods", "Transl.", "Orient.", "Pose", "MPJPE", "MPVPE",
                                                     "Cont.", "Non-col."]
    assert head[-1] == "APD goal (m)"
    assert "0.00*" in table and "axis-angle" in table
    assert json.dumps(res.as_dict(), default=float)


def test_diversity_of_samples():
    goals = np.zeros((2, 2, 3))
    goals[:, 1] = [0.0, 3.0, 4.0]                                       # 5 m apart
    d = evaluate_diversity(goal_samples=goals, joint_samples=np.zeros((2, 2, K, 55, 3)))
    assert (d.goal_apd_m, d.pose_apd_mm, d.samples_per_condition, d.conditions) == (5.0, 0.0, 2, 2)
    with pytest.raises(EvalInputError, match="disagree"):
        evaluate_diversity(goal_samples=goals, latent_samples=np.zeros((2, 3, K, 32)))


def test_baseline_command_on_a_generated_dataset(tmp_path, capsys):
    from demos_ros.core.body.prior import VPoser
    from demos_ros.core.dataset.config import DatasetConfig
    from demos_ros.core.dataset.generate import generate_dataset
    from demos_ros.core.eval.cli import main

    torch.manual_seed(0)
    ckpt = VPoser().eval().save(tmp_path / "prior.pt")
    out = tmp_path / "ds"
    generate_dataset(out, 2, 1, seed=3, workers=1, source="synthetic", progress=False,
                     cfg=DatasetConfig(motion_seconds=4.0, test_fraction=0.5, prior_checkpoint=str(ckpt)))
    js = tmp_path / "eval.json"
    assert main(["baseline", "--dataset", str(out), "--max-samples", "3", "--quiet", "--json", str(js)]) == 0
    table = capsys.readouterr().out
    assert "| P-GT |" in table and "| Constant velocity |" in table and "| Static |" in table
    rows = json.loads(js.read_text())["rows"]
    gt, cv = rows["P-GT"], rows["Constant velocity"]
    assert gt["samples"] == 3 and gt["pose_space"] == "latent"
    assert gt["mpjpe_mm"] == 0.0 and gt["fd_motion"] == pytest.approx(0.0, abs=1e-6)
    assert cv["mpjpe_mm"] > 0 and 0.0 <= cv["non_collision"] <= 1.0
    assert main(["baseline", "--dataset", str(tmp_path / "missing"), "--quiet"]) == 2
