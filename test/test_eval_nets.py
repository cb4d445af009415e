"""`python -m demos_ros.core.eval nets`: trained-network rows, scene-zeroed rows, diversity, bad checkpoints."""
import contextlib
import io
import json
import shutil

import numpy as np
import pytest
import torch

from demos_ros.core.dataset.config import DatasetConfig
from demos_ros.core.dataset.generate import generate_dataset
from demos_ros.core.eval import cli
from demos_ros.core.eval import nets as evalnets
from demos_ros.core.nets import bundle
from demos_ros.core.nets.checkpoint import CheckpointError
from demos_ros.core.nets.inputs import network_inputs
from demos_ros.core.perception import PerceptionConfig
from nets_samples import save_tiny_set, synthetic_batch


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    torch.set_num_threads(1)
    root = tmp_path_factory.mktemp("evalnets")
    ds = root / "ds"
    generate_dataset(ds, num_scenes=2, motions_per_scene=1, seed=3, workers=1, source="synthetic",
                     cfg=DatasetConfig(motion_seconds=4.0, test_fraction=0.5, precompute_perception=True),
                     progress=False)
    a, b = save_tiny_set(root / "a", 0), save_tiny_set(root / "b", 1)
    return root, ds, a, b


def _run(setup, capsys, *extra, name="run.json"):
    root, ds, a, b = setup
    out = root / name
    rc = cli.main(["nets", "--dataset", str(ds), "--checkpoints", f"Backbone={a}", f"+SAP={b}",
                   "--max-samples", "2", "--samples", "2", "--quiet", "--json", str(out), *extra])
    text = capsys.readouterr().out
    return rc, text, (json.loads(out.read_text()) if rc == 0 else None)


@pytest.fixture(scope="module")
def first_run(setup):
    """One end-to-end run (seed 0) shared by the tests below."""
    root, ds, a, b = setup
    out = root / "first.json"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = cli.main(["nets", "--dataset", str(ds), "--checkpoints", f"Backbone={a}", f"+SAP={b}",
                       "--max-samples", "2", "--samples", "2", "--quiet", "--json", str(out)])
    return rc, buf.getvalue(), json.loads(out.read_text())


def test_command_prints_one_table_with_baseline_network_and_scene_zeroed_rows(first_run):
    rc, text, res = first_run
    assert rc == 0
    table = [line for line in text.splitlines() if line.startswith("| ")]
    names = [line.split("|")[1].strip() for line in table[1:]]
    assert names == ["P-GT", "Constant velocity", "Backbone", "Backbone (scene zeroed)", "+SAP", "+SAP (scene zeroed)"]
    assert "APD goal (m)" in table[0] and "MPJPE (mm)" in table[0]
    rows = res["rows"]
    assert rows["P-GT"]["mpjpe_mm"] == 0.0
    for name in ("Backbone", "+SAP"):
        r = rows[name]
        assert r["samples"] == 2 and r["mpjpe_mm"] > 0 and np.isfinite(r["transl_l1_m"])
        assert 0.0 <= r["non_collision"] <= 1.0
        div = r["diversity"]
        assert div["samples_per_condition"] == 2 and div["conditions"] == 2
        assert div["goal_apd_m"] > 0 and div["pose_apd_mm"] > 0          # GoalNet and PoseNet do sample
        assert rows[f"{name} (scene zeroed)"]["diversity"] is None
    # two different networks give two different rows
    assert rows["Backbone"]["mpjpe_mm"] != rows["+SAP"]["mpjpe_mm"]


def test_scene_zeroed_row_differs_from_the_network_row(first_run):
    rows = first_run[2]["rows"]
    assert rows["Backbone"]["transl_l1_m"] != rows["Backbone (scene zeroed)"]["transl_l1_m"]


def test_zero_scene_removes_the_scene_and_changes_the_prediction(setup):
    torch.manual_seed(0)
    nets = bundle.load_networks(setup[2], name="a")
    pcfg = PerceptionConfig()
    x1, frame1 = network_inputs(synthetic_batch(3, seed=1), num_points=nets.num_points)
    x2, _ = network_inputs(synthetic_batch(3, seed=2), num_points=nets.num_points)
    z1, z2 = evalnets.zero_scene(x1, pcfg), evalnets.zero_scene(x2, pcfg)
    assert not z1.sap_mask.any() and not z1.bep_mask.any() and not z1.points_mask.any()
    assert torch.all(z1.sap == pcfg.sap_empty_depth) and torch.all(z1.bep == pcfg.C0 - pcfg.bep_empty_depth)
    assert torch.equal(z1.start_pose, x1.start_pose) and torch.equal(z1.goal_t, x1.goal_t)
    with torch.no_grad():
        f1, f2 = nets.route.scene(x1), nets.route.scene(x2)
        g1, g2 = nets.route.scene(z1), nets.route.scene(z2)
    assert not torch.allclose(f1[0], f2[0])           # the scene feature sees the scene ...
    assert torch.allclose(g1, g2[[0, 0, 0]]) and torch.allclose(g1, g1[[0, 0, 0]])  # ... and nothing once zeroed
    m, m0 = evalnets.predict(nets, x1, frame1), evalnets.predict(nets, z1, frame1)
    assert m.t.shape == (3, 60, 3) and m.latent.shape == (3, 60, 32) and m.hand.shape == (3, 60, 2, 12)
    assert not np.allclose(m.t, m0.t) and not np.allclose(m.latent, m0.latent)


def test_results_are_deterministic_for_a_seed(setup, first_run, capsys):
    rc, _, again = _run(setup, capsys, name="again.json")
    assert rc == 0 and again["rows"] == first_run[2]["rows"]
    rc, _, other = _run(setup, capsys, "--seed", "5", name="other.json")
    assert rc == 0
    assert other["rows"]["Backbone"]["mpjpe_mm"] == first_run[2]["rows"]["Backbone"]["mpjpe_mm"]  # z^p = 0 row
    assert other["rows"]["Backbone"]["diversity"] != first_run[2]["rows"]["Backbone"]["diversity"]


@pytest.mark.parametrize("damage", ["missing", "corrupt"])
def test_a_missing_or_corrupt_checkpoint_is_an_error_naming_the_file(setup, tmp_path, caplog, damage):
    d = tmp_path / "ck"
    shutil.copytree(setup[2], d)
    f = d / bundle.POSE_FILE
    if damage == "missing":
        f.unlink()
    else:
        data = f.read_bytes()
        f.write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match=str(f)):
        bundle.load_networks(d)
    rc = cli.main(["nets", "--dataset", str(setup[1]), "--checkpoints", str(d), "--quiet"])
    assert rc == 2 and str(f) in caplog.text


def test_a_corrupt_prior_is_an_error_naming_it(setup, tmp_path, caplog):
    bad = tmp_path / "prior.pt"
    bad.write_bytes(b"not a checkpoint")
    rc = cli.main(["nets", "--dataset", str(setup[1]), "--checkpoints", str(setup[2]), "--prior", str(bad),
                   "--quiet"])
    assert rc == 2 and str(bad) in caplog.text


def test_show_draws_the_prediction_beside_the_recorded_motion(setup, tmp_path, capsys):
    root, ds, a, _ = setup
    out = tmp_path / "show"
    rc = cli.main(["show", "--dataset", str(ds), "--sample", "1", "--checkpoints", str(a), "--out", str(out),
                   "--every", "20"])
    assert rc == 0 and "side_by_side.png" in capsys.readouterr().out
    info = json.loads((out / "show.json").read_text())
    assert info["sample"] == 1 and info["transl_l1_m"] > 0 and sum(info["predicted_states"]) == 60
    for name in ("prediction", "recorded"):
        assert len(list((out / name).glob("frame_*.png"))) == 4          # T, T+20, T+40, T+60
    from PIL import Image
    w, h = Image.open(out / "side_by_side.png").size
    assert w > h                                                         # three frames wide, two motions high
    assert cli.main(["show", "--dataset", str(ds), "--sample", "999", "--checkpoints", str(a),
                     "--out", str(out)]) == 2
