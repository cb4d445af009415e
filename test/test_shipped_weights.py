"""The shipped networks (`demos_ros/weights`): present, checked, small, documented, and they predict."""
import json

import torch

from demos_ros.core.nets import bundle
from demos_ros.core.nets.hypothesis import hypothesise
from demos_ros.core.nets.inputs import network_inputs
from nets_samples import synthetic_batch

WEIGHTS = bundle.shipped_weights_dir()


def test_the_shipped_set_loads_with_every_file_checked():
    assert sorted(bundle.verify_manifest(WEIGHTS)) == sorted(bundle.NETWORK_FILES)
    nets = bundle.load_networks()
    assert nets.directory == WEIGHTS
    total = sum((WEIGHTS / f).stat().st_size for f in bundle.NETWORK_FILES)
    assert total <= 20e6                                   # issue budget: 20 MB for the three networks and the prior
    assert nets.route.config.scene.use_sap and nets.route.config.scene.use_bep    # the full model, not an ablation


def test_the_model_card_states_the_data_and_the_training_record():
    record = json.loads((WEIGHTS / "training.json").read_text())
    for name in ("goalnet", "routenet", "posenet"):
        r = record["networks"][name]
        assert r["epochs"] == 20 and r["train_samples"] > 1000 and r["last"]["val_loss"] > 0
    card = (WEIGHTS / "MODEL_CARD.md").read_text()
    for words in ("seed", "samples", "epochs", "wall time", "Transl", "MPJPE", "limits"):
        assert words.lower() in card.lower(), words


def test_the_shipped_networks_predict_a_finite_deterministic_hypothesis():
    nets = bundle.load_networks()
    x, _ = network_inputs(synthetic_batch(2, seed=4), None, nets.num_points)   # POINTS (< K1) real points each
    with torch.no_grad():
        a = hypothesise(nets.route, nets.pose, x, torch.Generator().manual_seed(0))
        b = hypothesise(nets.route, nets.pose, x, torch.Generator().manual_seed(0))
        pose = nets.prior.decode(a.pose.pose[0, :, :32])
    assert torch.equal(a.route_t, b.route_t) and torch.equal(a.pose.pose, b.pose.pose)
    assert torch.isfinite(a.route_t).all() and torch.isfinite(pose).all()
    assert a.route_t.shape == (2, 60, 3) and pose.shape[0] == 60
