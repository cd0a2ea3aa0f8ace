import dataclasses

import pytest
import torch

from evstereo.config import from_dict, to_dict
from evstereo.errors import ConfigError
from evstereo.losses import (
    LossConfig,
    SelfSupervisedLoss,
    cross_consistency,
    edge_aware_smoothness,
    gradient_consistency_multiscale,
    internal_loss,
    loss_weights_at,
    make_cross_pairs,
    make_internal_pairs,
)

H, W = 16, 24


class ConstantNet(torch.nn.Module):
    """Stand-in stereo net: a learnable constant disparity for both outputs."""

    def __init__(self, value: float) -> None:
        super().__init__()
        self.value = torch.nn.Parameter(torch.tensor(value))

    def forward(self, first, second):
        d = self.value * torch.ones(first.shape[0], 1, *first.shape[-2:])
        return d, d + 0.0


@pytest.fixture
def pair():
    gen = torch.Generator().manual_seed(0)
    texture = torch.rand(1, 1, H, W + 4, generator=gen)
    return texture[..., :W], texture[..., 2 : 2 + W]


def test_defaults_are_the_papers():
    cfg = LossConfig()
    assert (cfg.weight_gd, cfg.weight_sm, cfg.weight_cc, cfg.weight_itn) == (1, 0.1, 0.025, 0.005)
    assert cfg.rho == 1.0 and cfg.threshold_px == 2.0 and cfg.scales == (1,)
    assert cfg.gradient_form == "magnitude" and cfg.smoothness_normalisation == "mean"
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.rho = 1.5  # type: ignore[misc]


def test_config_round_trips_through_the_strict_loader():
    cfg = from_dict(LossConfig, {"scales": [1, 2, 4], "rho": 1.5, "ramp_steps": 100})
    assert cfg.scales == (1, 2, 4) and cfg.rho == 1.5
    assert from_dict(LossConfig, to_dict(cfg)) == cfg
    with pytest.raises(ConfigError, match="unknown key"):
        from_dict(LossConfig, {"lambda_gd": 1.0})
    with pytest.raises(ConfigError, match="gradient_form"):
        from_dict(LossConfig, {"gradient_form": "sobel"})


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"weight_cc": -1.0}, "weight_cc must be >= 0"),
        ({"rho": 0.0}, "rho must be > 0"),
        ({"scales": (1, 0)}, "scales must be positive integers"),
        ({"ramp_steps": -5}, "ramp_start_step and ramp_steps must be >= 0"),
        ({"ssim_window": 10}, "ssim_window must be odd"),
        ({"smoothness_normalisation": "max"}, "smoothness_normalisation must be"),
    ],
)
def test_config_rejects_bad_values(changes, message):
    with pytest.raises(ConfigError, match=message):
        LossConfig(**changes)


def test_weight_schedule_ramps_cc_and_itn_in_linearly():
    cfg = LossConfig(ramp_start_step=10, ramp_steps=20)
    for step, ramp in [(0, 0.0), (10, 0.0), (15, 0.25), (20, 0.5), (30, 1.0), (1000, 1.0)]:
        w = loss_weights_at(step, cfg)
        assert w.gd == 1.0 and w.sm == 0.1
        assert w.cc == pytest.approx(0.025 * ramp) and w.itn == pytest.approx(0.005 * ramp)
    step_cfg = LossConfig(ramp_start_step=5)
    assert loss_weights_at(4, step_cfg).cc == 0.0 and loss_weights_at(5, step_cfg).cc == 0.025
    assert loss_weights_at(0, LossConfig()).itn == 0.005
    with pytest.raises(ConfigError, match="step must be >= 0"):
        loss_weights_at(-1, cfg)


class ScriptedNet:
    """Stand-in for StereoPasses: returns the given outputs in order and records each call."""

    def __init__(self, *outputs):
        self.outputs = list(outputs)
        self.calls = []

    def __call__(self, what, left, right, left_modality=None, right_modality=None):
        self.calls.append((what, left_modality, right_modality))
        return self.outputs.pop(0)


def test_total_is_the_weighted_sum_of_the_terms(pair):
    left, right = pair
    cfg = LossConfig(scales=(1, 2), rho=1.5, ramp_start_step=0, ramp_steps=10)
    loss = SelfSupervisedLoss(cfg)
    d_left, d_right = torch.full((1, 1, H, W), 2.2), torch.full((1, 1, H, W), 1.9)
    cross = make_cross_pairs(left, right, d_left, d_right)
    internal = make_internal_pairs(left, right, d_left, d_right)
    first, second = torch.full_like(d_left, 2.0), torch.full_like(d_left, 2.5)
    net = ScriptedNet((d_left, d_right), (first, second), (first,), (second,))
    out = loss(net, left, right, step=5, left_kind="image", right_kind="voxel")
    assert [c[0] for c in net.calls] == ["both", "both", "pyramid", "pyramid"]
    assert net.calls[1][1:] == ("image", "voxel")  # mirrored: the intensity image first
    assert set(out) == {"gd", "sm", "cc", "itn", "total"}
    gd = gradient_consistency_multiscale(left, right, d_left, d_right, scales=(1, 2), rho=1.5)
    sm = 0.5 * (edge_aware_smoothness(d_left, left) + edge_aware_smoothness(d_right, right))
    cc = cross_consistency(
        d_left, d_right, first, second, mask_left=cross.mask_left, mask_right=cross.mask_right
    )
    itn = internal_loss([first, second], [internal.mask_left, internal.mask_right])
    for key, value in (("gd", gd), ("sm", sm), ("cc", cc), ("itn", itn)):
        torch.testing.assert_close(out[key], value)
    expected = gd + 0.1 * sm + 0.5 * 0.025 * cc + 0.5 * 0.005 * itn
    torch.testing.assert_close(out["total"], expected)
    assert loss.passes(5) == 6 and loss.term_weights(5)["cc"] == pytest.approx(0.0125)


def test_a_loss_image_replaces_the_right_input_in_gd_and_sm_only(pair):
    """``loss_right`` (data.loss_recon's reconstruction) is what L_gd and L_sm compare; the
    net's passes, L_cc's and L_itn's included, still get the voxel grid it reads."""
    left, image = pair
    voxel = torch.rand(1, 5, H, W, generator=torch.Generator().manual_seed(3))
    d_left, d_right = torch.full((1, 1, H, W), 2.2), torch.full((1, 1, H, W), 1.9)
    first, second = torch.full_like(d_left, 2.0), torch.full_like(d_left, 2.5)
    cfg = LossConfig(scales=(1, 2))
    seen = []

    class Recording(ScriptedNet):
        def __call__(self, what, first, second, *kinds):
            seen.append((first, second))
            return super().__call__(what, first, second, *kinds)

    net = Recording((d_left, d_right), (first, second), (first,), (second,))
    out = SelfSupervisedLoss(cfg)(
        net, left, voxel, left_kind="image", right_kind="voxel", loss_right=image
    )
    assert seen[0][1] is voxel, "the net reads the voxel grid, not the loss image"
    assert all(t is not image for inputs in seen for t in inputs), "no pass reads it"
    gd = gradient_consistency_multiscale(left, image, d_left, d_right, scales=(1, 2))
    sm = 0.5 * (edge_aware_smoothness(d_left, left) + edge_aware_smoothness(d_right, image))
    torch.testing.assert_close(out["gd"], gd)
    torch.testing.assert_close(out["sm"], sm)
    plain = SelfSupervisedLoss(cfg)(
        ScriptedNet((d_left, d_right), (first, second), (first,), (second,)), left, voxel
    )
    assert not torch.allclose(plain["gd"], out["gd"]), "without it L_gd sees the voxel grid"
    torch.testing.assert_close(plain["cc"], out["cc"])


def test_terms_with_zero_weight_make_no_passes(pair):
    left, right = pair
    d = torch.full((1, 1, H, W), 2.0)
    warm = SelfSupervisedLoss(LossConfig(ramp_start_step=100))
    assert not warm.needs_cross(50) and warm.needs_cross(100) and warm.needs_internal(100)
    assert warm.passes(50) == 2 and warm.passes(100) == 6
    net = ScriptedNet((d, d))
    out = warm(net, left, right, step=50)
    assert len(net.calls) == 1
    assert out["cc"] == 0 and out["itn"] == 0
    torch.testing.assert_close(out["total"], out["gd"] + 0.1 * out["sm"])


def test_a_training_step_with_all_four_terms_back_propagates(pair):
    left, right = pair
    constant = ConstantNet(3.0)

    def net(what, first, second, *kinds):
        d_left, d_right = constant(first, second)
        return (d_left, d_right) if what == "both" else (d_left,)

    out = SelfSupervisedLoss(LossConfig(scales=(1, 2)))(net, left, right)
    assert all(torch.isfinite(v) for v in out.values())
    assert out["cc"].item() == pytest.approx(0.0, abs=1e-6)  # a constant net is consistent
    assert out["itn"].item() == pytest.approx(3.0, rel=1e-5)  # and says 3 px on one view
    out["total"].backward()
    assert constant.value.grad is not None and torch.isfinite(constant.value.grad)
    assert constant.value.grad > 0  # 3 px is too far from the true 2 px


def test_a_registered_term_takes_its_weight_from_the_config(pair, monkeypatch):
    """A new term is one registration: its weight comes from ``LossConfig.weights`` (else its
    registered default), and it is added to the total like the paper's terms."""
    from evstereo.losses import terms

    monkeypatch.setattr(terms, "LOSS_TERMS", terms.Registry("loss term"))
    monkeypatch.setattr(
        "evstereo.losses.self_supervised.LOSS_TERMS", terms.LOSS_TERMS, raising=True
    )
    terms.register_term("gd", lambda inputs: inputs.disparity_left.mean(), always=True)
    terms.register_term(
        "tv", lambda inputs: inputs.disparity_left.abs().mean() * 0 + 4.0, default_weight=0.25
    )
    assert SelfSupervisedLoss().term_weights(0) == {"gd": 1.0, "tv": 0.25}
    loss = SelfSupervisedLoss(LossConfig(weights={"tv": 0.5}))
    assert loss.term_weights(0) == {"gd": 1.0, "tv": 0.5}
    left, right = pair
    d = torch.full((1, 1, H, W), 2.0)
    out = loss(ScriptedNet((d, d)), left, right, step=0)
    assert out["tv"].item() == pytest.approx(4.0)
    assert out["total"].item() == pytest.approx(2.0 + 0.5 * 4.0)
    with pytest.raises(ConfigError, match=r"unknown terms \['nope'\]; known: \['gd', 'tv'\]"):
        SelfSupervisedLoss(LossConfig(weights={"nope": 1.0})).term_weights(0)
    with pytest.raises(ConfigError, match="is the field weight_sm"):
        LossConfig(weights={"sm": 1.0})
    with pytest.raises(ConfigError, match=r"weights\['tv'\] must be a number >= 0"):
        LossConfig(weights={"tv": -1.0})
