"""Scene encoders: the spherical convolution's longitude ring is cyclic and its latitude is not;
the scene feature's parts follow the ablation switches."""
import dataclasses

import pytest
import torch

from demos_ros.core.nets.config import NetsConfig, SceneConfig
from demos_ros.core.nets.encoders import SAPEncoder, SceneEncoder
from demos_ros.core.nets.inputs import network_inputs
from nets_samples import synthetic_batch

torch.set_num_threads(1)


def _sap():
    torch.manual_seed(0)
    enc = SAPEncoder(shape=(36, 18), channels=(8, 8, 8), kernel=3).eval()
    g = torch.Generator().manual_seed(1)
    return enc, 5 * torch.rand(2, 36, 18, generator=g), torch.rand(2, 36, 18, generator=g) > 0.3


@pytest.mark.parametrize("shift", [1, -1, 5])
def test_rolling_the_sap_along_longitude_rolls_the_features(shift):
    enc, sap, mask = _sap()
    with torch.no_grad():
        f = enc.features(sap, mask)                                            # (B, C, 36, 18)
        g = enc.features(sap.roll(shift, 1), mask.roll(shift, 1))
    assert f.shape == (2, 8, 36, 18)
    torch.testing.assert_close(g, f.roll(shift, 2), atol=1e-6, rtol=1e-5)


def test_latitude_is_not_cyclic_but_longitude_is():
    enc, sap, mask = _sap()
    with torch.no_grad():
        f = enc.features(sap, mask)
        a, b = sap.clone(), sap.clone()
        a[:, :, 0] += 3.0                                                      # change the south pole row
        b[:, 0, :] += 3.0                                                      # change longitude bin 0
        fa, fb = enc.features(a, mask), enc.features(b, mask)
        rolled = enc.features(sap.roll(1, 2), mask.roll(1, 2))
    # 3 layers of kernel 3 reach 3 bins: the north rows never see the south row...
    assert torch.equal(fa[..., -3:], f[..., -3:])
    assert not torch.equal(fa[..., :3], f[..., :3])
    # ... while bin 0's change reaches bin 35 across the wrap
    assert not torch.equal(fb[:, :, -1], f[:, :, -1])
    # and rolling along latitude is not a symmetry
    assert not torch.allclose(rolled, f.roll(1, 3), atol=1e-3)


@pytest.mark.parametrize("parts, dim", [((True, False, False), 128), ((True, True, False), 384),
                                        ((True, True, True), 512), ((False, False, True), 128)])
def test_scene_feature_parts(parts, dim):
    cfg = dataclasses.replace(NetsConfig().scene, use_points=parts[0], use_sap=parts[1], use_bep=parts[2])
    enc = SceneEncoder.build(cfg)
    x, _ = network_inputs(synthetic_batch(B=2))
    assert enc.out_dim == dim and enc(x).shape == (2, dim)


def test_missing_scene_input_is_a_clear_error():
    x, _ = network_inputs({k: v for k, v in synthetic_batch(B=1).items() if k not in ("sap", "sap_mask")})
    with pytest.raises(ValueError, match="SAP map"):
        SceneEncoder.build(SceneConfig())(x)
    with pytest.raises(ValueError, match="at least one"):
        SceneConfig(use_points=False, use_sap=False, use_bep=False)
