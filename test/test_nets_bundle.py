"""`demos_ros.core.nets.bundle`: loading a set of networks with its checksums, and the shipped set."""
import shutil

import pytest

from demos_ros.core.nets import bundle
from demos_ros.core.nets.checkpoint import CheckpointError
from nets_samples import save_tiny_set, tiny_config


@pytest.fixture(scope="module")
def tiny_set(tmp_path_factory):
    return save_tiny_set(tmp_path_factory.mktemp("set"), manifest=True)


def test_a_set_loads_with_its_prior_and_names_itself(tiny_set):
    nets = bundle.load_networks(tiny_set, name="Ours")
    assert nets.name == "Ours" and nets.directory == tiny_set
    assert not nets.route.training and not nets.pose.training and not nets.prior.training
    assert nets.num_points == tiny_config().scene.num_points
    assert bundle.load_networks(tiny_set).name == tiny_set.name


@pytest.mark.parametrize("damage", ["missing", "flipped byte", "bad manifest line"])
def test_a_damaged_file_is_an_error_naming_it(tiny_set, tmp_path, damage):
    d = tmp_path / "copy"
    shutil.copytree(tiny_set, d)
    f = d / bundle.PRIOR_FILE                       # the prior has no checksum of its own: the manifest guards it
    if damage == "missing":
        f.unlink()
    elif damage == "flipped byte":
        data = bytearray(f.read_bytes())
        data[len(data) // 2] ^= 0xFF
        f.write_bytes(bytes(data))
    else:
        f = d / bundle.MANIFEST_FILE
        f.write_text(f.read_text() + "not a checksum line\n")
    with pytest.raises(CheckpointError, match=str(f)):
        bundle.load_networks(d)


def test_a_set_without_a_manifest_still_loads_and_a_missing_directory_is_named(tiny_set, tmp_path):
    d = tmp_path / "plain"
    shutil.copytree(tiny_set, d)
    (d / bundle.MANIFEST_FILE).unlink()
    assert bundle.verify_manifest(d) == []
    bundle.load_networks(d)
    with pytest.raises(CheckpointError, match="nowhere"):
        bundle.load_networks(tmp_path / "nowhere")


def test_the_weights_directory_follows_the_environment(monkeypatch, tmp_path):
    assert bundle.shipped_weights_dir().name == "weights"
    monkeypatch.setenv("DEMOS_ROS_WEIGHTS_DIR", str(tmp_path))
    assert bundle.shipped_weights_dir() == tmp_path
