"""Network checkpoints: round trip with the config, fp16 storage, and clear errors naming the file."""
import pytest
import torch

from demos_ros.core.nets.checkpoint import CheckpointError, read_checkpoint, save_network
from demos_ros.core.nets.goalnet import GoalNet
from demos_ros.core.nets.inputs import network_inputs
from demos_ros.core.nets.posenet import PoseNet
from demos_ros.core.nets.routenet import RouteNet
from nets_samples import synthetic_batch, tiny_config

torch.set_num_threads(1)


@pytest.mark.parametrize("cls", [GoalNet, RouteNet, PoseNet])
def test_round_trip(tmp_path, cls):
    torch.manual_seed(0)
    cfg = tiny_config(use_bep=False)
    net = cls.build(cfg).eval()
    path = save_network(net, tmp_path / "net.pt", meta={"epochs": 0})
    back = cls.from_checkpoint(path)
    assert back.config == cfg and not back.training
    for (k, a), (_, b) in zip(net.state_dict().items(), back.state_dict().items()):
        assert torch.equal(a, b), k
    assert read_checkpoint(path)["meta"] == {"epochs": 0}


def test_half_storage_is_smaller_and_close(tmp_path):
    torch.manual_seed(0)
    net = RouteNet.build(tiny_config()).eval()
    full = save_network(net, tmp_path / "full.pt")
    half = save_network(net, tmp_path / "half.pt", half=True)
    assert half.stat().st_size < 0.6 * full.stat().st_size
    back = RouteNet.from_checkpoint(half)
    assert all(p.dtype == torch.float32 for p in back.parameters())
    x, _ = network_inputs(synthetic_batch(B=2))
    with torch.no_grad():
        torch.testing.assert_close(back(x)[0], net(x)[0], atol=5e-3, rtol=5e-3)


def test_missing_corrupt_and_wrong_files_name_the_file(tmp_path):
    with pytest.raises(CheckpointError, match="nope.pt does not exist"):
        GoalNet.from_checkpoint(tmp_path / "nope.pt")
    path = save_network(GoalNet.build(tiny_config()), tmp_path / "goal.pt")
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    bad = tmp_path / "flipped.pt"
    bad.write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match="flipped.pt: sha256 mismatch"):
        GoalNet.from_checkpoint(bad)
    short = tmp_path / "short.pt"
    short.write_bytes(path.read_bytes()[:-100])
    with pytest.raises(CheckpointError, match="short.pt: sha256 mismatch"):
        GoalNet.from_checkpoint(short)
    junk = tmp_path / "junk.pt"
    torch.save({"a": torch.zeros(1)}, junk)
    with pytest.raises(CheckpointError, match="junk.pt: not a demos_ros network checkpoint"):
        GoalNet.from_checkpoint(junk)
    with pytest.raises(CheckpointError, match="goal.pt: holds a GoalNet, not a RouteNet"):
        RouteNet.from_checkpoint(path)
