"""`python -m demos_ros.core.synthesis`: scans from files, procedural rooms, outputs, bad input."""
import json

import numpy as np
import open3d as o3d
import pytest

from demos_ros.core.synthesis import cli
from nets_samples import save_tiny_set
from synthesis_scenes import furnished_cloud


@pytest.fixture(scope="module")
def weights(tmp_path_factory):
    return save_tiny_set(tmp_path_factory.mktemp("weights"))


@pytest.fixture(scope="module")
def scans(tmp_path_factory):
    d = tmp_path_factory.mktemp("scans")
    pts = furnished_cloud()
    np.save(d / "room.npy", pts)
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts.astype(np.float64)))
    o3d.io.write_point_cloud(str(d / "room.ply"), pcd)
    o3d.io.write_point_cloud(str(d / "room.pcd"), pcd)
    (d / "broken.ply").write_text("ply\nformat ascii 1.0\nelement vertex 3\nend_header\n1 2\n")
    np.save(d / "flat.npy", np.zeros((10, 2)))
    return d


@pytest.mark.parametrize("name", ["room.npy", "room.ply", "room.pcd"])
def test_a_scan_file_gives_a_motion_a_record_and_a_summary(weights, scans, tmp_path, name, capsys):
    out = tmp_path / "out"
    rc = cli.main(["--cloud", str(scans / name), "--start=-1.5,0,0", "--goal=2,-1", "--seconds", "0.5",
                   "--weights", str(weights), "--out", str(out), "--no-video"])
    assert rc == 0 and "wrote" in capsys.readouterr().out
    rec = np.load(out / "motion.npz")
    assert rec["t"].shape == (15, 3) and rec["body_pose"].shape == (15, 21, 3) and rec["joints"].shape == (15, 55, 3)
    s = json.loads((out / "summary.json").read_text())
    assert s["ticks"] == 15 and s["method"] == "demos" and s["goal"] == [2.0, -1.0] and not s["refused_goals"]
    assert set(s["parts_ms"]) == {"scene", "perception", "networks", "blending", "astar"}


def test_an_unreachable_goal_is_reported_in_the_summary(weights, scans, tmp_path):
    out = tmp_path / "out"
    assert cli.main(["--cloud", str(scans / "room.npy"), "--start=-1.5,0,0", "--goal", "0.7,0", "--seconds", "0.2",
                     "--weights", str(weights), "--out", str(out), "--no-video", "--method", "concat"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["refused_goals"] and "obstacle" in s["refused_goals"][0] and not s["goal_reached"]


@pytest.mark.parametrize("name, words", [("missing.ply", "does not exist"), ("broken.ply", "broken.ply"),
                                         ("flat.npy", "(N, 3)"), ("room.txt", "does not exist")])
def test_a_bad_scan_file_is_one_error_naming_it(weights, scans, tmp_path, caplog, name, words):
    rc = cli.main(["--cloud", str(scans / name), "--start", "0,0,0", "--weights", str(weights),
                   "--out", str(tmp_path / "o"), "--no-video"])
    assert rc == 2 and words in caplog.text


def test_missing_weights_are_one_error_naming_the_file(scans, tmp_path, caplog):
    rc = cli.main(["--cloud", str(scans / "room.npy"), "--start", "0,0,0", "--weights", str(tmp_path / "none"),
                   "--out", str(tmp_path / "o"), "--no-video"])
    assert rc == 2 and str(tmp_path / "none") in caplog.text


def test_a_procedural_room_renders_a_video(weights, tmp_path):
    out = tmp_path / "room"
    assert cli.main(["--scene", "room", "--seed", "1", "--seconds", "0.3", "--weights", str(weights),
                     "--out", str(out), "--every", "3"]) == 0
    assert (out / "motion.mp4").stat().st_size > 0


def test_methods_render_side_by_side_with_the_moving_obstacles(weights):
    import imageio.v3 as iio

    from demos_ros.core.body.model import BodyModel
    from demos_ros.core.nets.bundle import load_networks
    from demos_ros.core.synthesis.config import SynthesisConfig
    from demos_ros.core.synthesis.offline import scenario_source, synthesise
    from demos_ros.core.world.config import WorldConfig
    bm, nets, cfg = BodyModel.from_config(), load_networks(weights), SynthesisConfig.from_config()
    source = scenario_source("person_crossing", 0, WorldConfig.from_config(), bm)
    assert any(o.is_active(0.0) for o in source.obstacles)                  # the person walks from the start
    results = {m: synthesise(source, nets, bm, cfg, 0.2, m, 0) for m in ("demos", "concat")}
    one, _ = cli.motion_frames(results["demos"], source, bm, 3)
    path = cli.render_side_by_side(results, source, bm, weights.parent / "side" / "person_crossing.mp4", 3)
    video = iio.imread(path, index=None)                                    # (F, H, W, 3)
    assert video.shape[0] == len(one) == 2 and video.shape[2] == 2 * one[0].shape[1]
    assert video.shape[1] == one[0].shape[0]
    r, g, b = (video[..., c].astype(int) for c in range(3))
    red = (r > 230) & (g < 80) & (b < 80) & (abs(g - b) < 15)             # red points, not the crimson path
    assert red[:, :, : one[0].shape[1]].any() and red[:, :, one[0].shape[1]:].any()   # the person in both panels
