"""Forward/backward, shapes, mirroring, splitting and determinism of the stereo nets."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from evstereo.errors import ConfigError, ShapeError
from evstereo.stereo import Modality, StereoOutput, build, mirror, to_modality_specific

NETS = ["aanet", "deeppruner"]
COMBOS = {
    "image/image": (Modality("image", 1), Modality("image", 1)),
    "image/recon": (Modality("image", 1), Modality("recon", 1)),
    "image3/voxel5": (Modality("image", 3), Modality("voxel", 5)),
}


def _inputs(config, n=1, h=32, w=48, seed=0):
    g = torch.Generator().manual_seed(seed)
    left = torch.rand(n, config.left_modality.channels, h, w, generator=g)
    right = torch.rand(n, config.right_modality.channels, h, w, generator=g)
    return left, right


@pytest.mark.parametrize("name", NETS)
@pytest.mark.parametrize("sharing", ["shared", "modality_specific"])
@pytest.mark.parametrize("combo", list(COMBOS))
def test_forward_backward(tiny, name, sharing, combo) -> None:
    left_m, right_m = COMBOS[combo]
    config = tiny(name, feature_sharing=sharing, left_modality=left_m, right_modality=right_m)
    torch.manual_seed(0)
    net = build(config)
    left, right = _inputs(config)
    out = net(left, right)
    assert isinstance(out, StereoOutput)
    assert out.disparity.shape == (1, 1, 32, 48)
    assert out.pyramid[-1] is out.disparity
    assert len(out.pyramid) == len(out.pyramid_scales)
    assert all(p.shape == (1, 1, 32, 48) for p in out.pyramid)
    assert (out.disparity >= 0).all() and torch.isfinite(out.disparity).all()
    sum(p.mean() for p in out.pyramid).backward()
    grads = [p.grad for p in net.features.parameters()]
    assert all(g is not None and torch.isfinite(g).all() for g in grads)
    n_trunks = 1 if sharing == "shared" or left_m.kind == right_m.kind else 2
    assert len(net.features.trunks) == n_trunks
    n_stems = (
        n_trunks if sharing == "modality_specific" else len({left_m.channels, right_m.channels})
    )
    assert len(net.features.stems) == n_stems


@pytest.mark.parametrize("name", NETS)
def test_odd_sizes_and_range(tiny, name) -> None:
    net = build(tiny(name)).eval()
    left, right = _inputs(net.config, n=2, h=37, w=53)
    with torch.no_grad():
        out = net(left, right)
    assert out.disparity.shape == (2, 1, 37, 53)
    assert all(p.shape == (2, 1, 37, 53) for p in out.pyramid)
    assert all(v.shape == (2, 1, 37, 53) for v in out.extras.values())
    assert float(out.disparity.max()) <= net.config.max_disp_px * 1.5
    if name == "deeppruner":
        low, high = out.extras["min_disparity"], out.extras["max_disparity"]
        assert (low >= 0).all() and (low <= high + 1e-5).all()
        assert (high <= net.config.max_disp_px + 1e-4).all()


@pytest.mark.parametrize("name", NETS)
def test_predict_both_and_mirroring(tiny, name) -> None:
    config = tiny(name, left_modality=Modality("image", 3), right_modality=Modality("voxel", 5))
    net = build(config).eval()
    left, right = _inputs(config, h=37, w=53)
    with torch.no_grad():
        d_left, d_right = net.predict_both(left, right)
        # the mirrored rig: flipped right view (voxel) on the left, flipped left image on the right
        m_left, m_right = net.predict_both(
            mirror(right), mirror(left), left_modality="voxel", right_modality="image"
        )
    assert d_left.shape == d_right.shape == (1, 1, 37, 53)
    assert (d_left >= 0).all() and (d_right >= 0).all()
    assert torch.allclose(m_left, mirror(d_right), atol=1e-6)
    assert torch.allclose(m_right, mirror(d_left), atol=1e-6)
    assert not torch.allclose(d_left, mirror(d_right))  # the two passes differ


@pytest.mark.parametrize("name", NETS)
@pytest.mark.parametrize("combo", ["image/recon", "image3/voxel5"])
def test_split_shared_gives_identical_outputs(tiny, name, combo) -> None:
    left_m, right_m = COMBOS[combo]
    config = tiny(name, feature_sharing="shared", left_modality=left_m, right_modality=right_m)
    torch.manual_seed(1)
    shared = build(config).eval()
    split = shared.split_shared_features()
    assert split.config.feature_sharing == "modality_specific"
    assert sorted(split.features.trunks) == sorted({left_m.kind, right_m.kind})
    assert shared.config.feature_sharing == "shared"  # the original is untouched
    left, right = _inputs(config, h=37, w=53)
    with torch.no_grad():
        a, b = shared.predict_both(left, right), split.predict_both(left, right)
    # equal up to float rounding: the shared trunk runs both views as one batch
    torch.testing.assert_close(a[0], b[0], rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(a[1], b[1], rtol=1e-5, atol=1e-5)
    # the branches are independent copies now
    p = next(split.features.trunks[left_m.kind].parameters())
    q = next(split.features.trunks[right_m.kind].parameters())
    assert p is not q and torch.equal(p, q)
    with pytest.raises(ConfigError, match="only shared"):
        to_modality_specific(split)


@pytest.mark.parametrize("name", NETS)
def test_eval_is_deterministic(tiny, name) -> None:
    net = build(tiny(name)).eval()
    left, right = _inputs(net.config)
    with torch.no_grad():
        assert torch.equal(net(left, right).disparity, net(left, right).disparity)


def test_deeppruner_training_init_follows_seed(tiny) -> None:
    net = build(tiny("deeppruner")).train()
    left, right = _inputs(net.config)
    torch.manual_seed(3)
    a = net(left, right).pyramid[0]
    torch.manual_seed(3)
    b = net(left, right).pyramid[0]
    c = net(left, right).pyramid[0]
    assert torch.equal(a, b) and not torch.equal(a, c)
    net.generator = torch.Generator().manual_seed(4)
    d = net(left, right).pyramid[0]
    net.generator = torch.Generator().manual_seed(4)
    assert torch.equal(d, net(left, right).pyramid[0])


def test_mean_correlation_option(tiny) -> None:
    net = build(tiny("aanet", correlation="mean"))
    assert not any("temperature" in n for n, _ in net.named_parameters())
    left, right = _inputs(net.config)
    assert net(left, right).disparity.shape == (1, 1, 32, 48)


def test_input_errors(tiny) -> None:
    net = build(tiny("aanet"))
    left, right = _inputs(net.config)
    with pytest.raises(ShapeError, match="share N, H and W"):
        net(left, right[..., :40])
    with pytest.raises(ShapeError, match=r"\(N, C, H, W\)"):
        net(left[0], right[0])
    with pytest.raises(ShapeError, match=r"'recon' input must be \(N, 1, H, W\)"):
        net(left, torch.rand(1, 3, 32, 48))
    with pytest.raises(ShapeError, match="float"):
        net(left.to(torch.uint8), right)
    with pytest.raises(ConfigError, match=r"no feature branch for modality 'voxel'"):
        net(left, right, right_modality="voxel")


def test_output_is_frozen(tiny) -> None:
    net = build(tiny("aanet")).eval()
    out = net(*_inputs(net.config))
    with pytest.raises(dataclasses.FrozenInstanceError):
        out.disparity = out.disparity  # type: ignore[misc]


def test_shared_branch_normalises_both_views_together(tiny) -> None:
    """In training, a shared trunk's BatchNorm sees both views in one batch, so its running
    statistics describe what the net was trained on (two separate calls made eval collapse)."""
    config = tiny("aanet", feature_sharing="shared")
    net = build(config).train()
    calls = []
    trunk = net.features.trunks["shared"]
    handle = trunk.register_forward_hook(lambda module, inputs, output: calls.append(inputs[0]))
    left, right = _inputs(config, h=32, w=48)
    net(left, right)
    handle.remove()
    assert len(calls) == 1 and calls[0].shape[0] == 2 * left.shape[0]


def test_deformable_forward_without_torchvision_matches_torchvision():
    from torchvision.ops import deform_conv2d as reference

    from evstereo.stereo.deform import deform_conv2d

    gen = torch.Generator().manual_seed(0)
    x = torch.randn(2, 8, 10, 12, generator=gen)
    weight = torch.randn(6, 8, 3, 3, generator=gen, requires_grad=True)
    offset = torch.randn(2, 2 * 2 * 9, 10, 12, generator=gen)
    mask = torch.rand(2, 2 * 9, 10, 12, generator=gen)
    with torch.no_grad():
        fast = deform_conv2d(x, offset, weight, mask=mask, padding=2, dilation=2)
    expected = reference(x, offset, weight, padding=2, dilation=2, mask=mask)
    assert fast.shape == (2, 6, 10, 12)
    assert torch.equal(fast, expected)
    trained = deform_conv2d(x, offset, weight, mask=mask, padding=2, dilation=2)
    trained.sum().backward()
    assert weight.grad is not None and weight.grad.shape == (6, 8, 3, 3)
