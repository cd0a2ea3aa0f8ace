"""Tests of the recurrent cells and blocks."""

from __future__ import annotations

import pytest
import torch

from evstereo.recon.layers import (
    ConvGRUCell,
    ConvLSTMCell,
    ResidualBlock,
    recurrent_cell,
    zero_state,
)


def test_convlstm_shapes_and_zero_state_equivalence() -> None:
    torch.manual_seed(0)
    cell = ConvLSTMCell(3, 4, kernel_size=3)
    x = torch.randn(2, 3, 5, 7)
    h, c = cell(x, None)
    assert h.shape == c.shape == (2, 4, 5, 7)
    zeros = torch.zeros(2, 4, 5, 7)
    h0, c0 = cell(x, (zeros, zeros))
    torch.testing.assert_close(h, h0)
    torch.testing.assert_close(c, c0)
    assert h.abs().max() < 1.0  # o * tanh(c)


def test_convgru_shapes_and_state_matters() -> None:
    torch.manual_seed(0)
    cell = ConvGRUCell(3, 4, kernel_size=3)
    x = torch.randn(1, 3, 6, 6)
    h1 = cell(x, None)
    h2 = cell(x, h1)
    assert h1.shape == (1, 4, 6, 6)
    assert not torch.allclose(h1, h2)


def test_convgru_gradcheck_float64() -> None:
    torch.manual_seed(0)
    cell = ConvGRUCell(2, 2, kernel_size=3).double()
    x = torch.randn(1, 2, 4, 4, dtype=torch.float64, requires_grad=True)
    h = torch.randn(1, 2, 4, 4, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(lambda a, b: cell(a, b), (x, h))


def test_residual_block_keeps_shape() -> None:
    block = ResidualBlock(4)
    x = torch.randn(1, 4, 5, 3)
    y = block(x)
    assert y.shape == x.shape and (y >= 0).all()


def test_unknown_cell_kind() -> None:
    with pytest.raises(ValueError, match="'convlstm' or 'convgru'"):
        recurrent_cell("lstm", 1, 1, kernel_size=3)


def test_zero_state_follows_a_channels_last_input():
    x = torch.randn(2, 5, 6, 7).contiguous(memory_format=torch.channels_last)
    assert zero_state(x, 3).is_contiguous(memory_format=torch.channels_last)
    assert zero_state(x.contiguous(), 3).is_contiguous()
    assert zero_state(x, 3).shape == (2, 3, 6, 7) and not zero_state(x, 3).any()
    cell = ConvGRUCell(5, 4).to(memory_format=torch.channels_last)
    state = cell(x, None)
    assert state.is_contiguous(memory_format=torch.channels_last)
    assert cell(x, state).is_contiguous(memory_format=torch.channels_last)
    hidden, memory = ConvLSTMCell(5, 4).to(memory_format=torch.channels_last)(x, None)
    assert hidden.shape == memory.shape == (2, 4, 6, 7)
