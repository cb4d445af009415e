"""The paper's ablation rows as NetsConfig changes (`demos_ros.core.train.ablation`)."""
import pytest

from demos_ros.core.nets.config import NetsConfig
from demos_ros.core.nets.posenet import PoseNet
from demos_ros.core.nets.routenet import RouteNet
from demos_ros.core.train.ablation import VARIANTS, ablation_config


def test_each_row_adds_one_component_to_the_one_above():
    cfg = NetsConfig.from_config()
    rows = [ablation_config(cfg, v) for v in ("backbone", "abs", "sap", "bep")]
    switches = [(r.scene.use_points, r.scene.use_sap, r.scene.use_bep, r.loss.lambdas[5:] != (0.0, 0.0)) for r in rows]
    assert switches == [(True, False, False, False), (True, False, False, True),
                        (True, True, False, True), (True, True, True, True)]
    assert rows[-1] == cfg                                    # +BEP is the configured model
    assert rows[0].loss.lambdas[:5] == cfg.loss.lambdas[:5]   # the other weights stay
    assert [VARIANTS[v][0] for v in ("backbone", "abs", "sap", "bep")] == ["Backbone", "+ABS", "+SAP", "+BEP"]


def test_the_scene_feature_grows_row_by_row():
    cfg = NetsConfig.from_config()
    s = cfg.scene
    dims = [sum(RouteNet.build(ablation_config(cfg, v)).condition_dim) for v in ("backbone", "abs", "sap", "bep")]
    assert dims[0] == dims[1] and dims[2] - dims[1] == s.f_a_dim and dims[3] - dims[2] == s.f_b_dim
    PoseNet.build(ablation_config(cfg, "sap"))                # PoseNet's condition follows


def test_an_unknown_row_is_refused():
    with pytest.raises(ValueError, match="backbone"):
        ablation_config(NetsConfig(), "everything")
