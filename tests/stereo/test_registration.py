"""A new stereo net is one class plus one registration (the example of docs/networks.md)."""

from __future__ import annotations

from dataclasses import dataclass

import pytest
import torch

from evstereo.errors import ConfigError
from evstereo.stereo import StereoConfig, build, build_from_name, known_nets, register
from evstereo.stereo.base import StereoNet
from evstereo.stereo.config import PRESETS
from evstereo.stereo.cost import correlation_volume, soft_argmin
from evstereo.stereo.registry import NET_OPTIONS, NETS


@dataclass(frozen=True)
class TinyOptions:
    sharpness: float = 1.0


class TinyNet(StereoNet):
    pyramid_outputs = 1

    def _predict(self, left, right):
        scale = self.config.scales[0]
        sharpness = self.config.net_options(TinyOptions).sharpness
        volume = correlation_volume(
            left.pyramid[0], right.pyramid[0], self.config.max_disp_px // scale
        )
        return [soft_argmin(sharpness * volume)], [scale], {}


@pytest.fixture
def tinynet():
    register("tinynet", presets={"cpu": StereoConfig(name="tinynet")}, options=TinyOptions)(TinyNet)
    yield
    NETS._entries.pop("tinynet")
    NET_OPTIONS.pop("tinynet")
    PRESETS.pop(("tinynet", "cpu"))


def test_a_registered_net_builds_from_its_name_and_runs(tinynet):
    assert "tinynet" in known_nets()
    net = build_from_name("tinynet")
    assert isinstance(net, TinyNet)
    with torch.no_grad():
        out = net(torch.rand(1, 1, 32, 48), torch.rand(1, 1, 32, 48))
    assert out.disparity.shape == (1, 1, 32, 48)
    assert float(out.disparity.min()) >= 0 and float(out.disparity.max()) <= 48
    with pytest.raises(ConfigError, match="already registered"):
        register("tinynet")(TinyNet)


def test_a_registered_net_takes_its_own_options_without_a_config_section(tinynet):
    sharp = build_from_name("tinynet", options={"sharpness": 4.0})
    assert sharp.config.net_options(TinyOptions) == TinyOptions(sharpness=4.0)
    assert build_from_name("tinynet").config.net_options(TinyOptions) == TinyOptions()
    torch.manual_seed(0)
    left, right = torch.rand(1, 1, 32, 48), torch.rand(1, 1, 32, 48)
    plain = build_from_name("tinynet")
    sharp.load_state_dict(plain.state_dict())
    with torch.no_grad():
        assert not torch.allclose(sharp(left, right).disparity, plain(left, right).disparity)
    with pytest.raises(ConfigError, match="'tinynet' options"):
        build_from_name("tinynet", options={"sharpnes": 2.0})
    with pytest.raises(ConfigError, match="'aanet' takes no options"):
        build_from_name("aanet", options={"sharpness": 2.0})


def test_a_preset_of_another_net_is_refused():
    with pytest.raises(ConfigError, match="preset of 'other' is a config of 'aanet'"):
        register("other", presets={"cpu": StereoConfig(name="aanet")})


def test_an_unknown_name_lists_the_known_ones():
    with pytest.raises(ConfigError, match=r"unknown stereo net 'psm'; known: \['aanet'"):
        build(StereoConfig(name="psm"))
