import torch

from evstereo.losses import occlusion_mask


def test_hand_case_both_views():
    d_left = torch.full((1, 1, 2, 12), 2.0)
    d_right = torch.full((1, 1, 2, 12), 2.0)
    d_right[..., 5] = 9.0  # right column 5 disagrees: left column 7 looks at it
    d_left[..., 9] = 6.0  # left column 9 disagrees: right column 7 looks at it
    m_left, m_right = occlusion_mask(d_left, d_right, 2.0)
    assert m_left.dtype == torch.bool and m_left.shape == d_left.shape
    expected_left = [c not in (0, 1, 7) for c in range(12)]
    # column 9: D^l = 6 -> right column 3, D^r = 2, |6 - 2| >= 2
    expected_left[9] = False
    assert m_left[0, 0, 0].tolist() == expected_left
    expected_right = [c not in (10, 11) for c in range(12)]
    expected_right[5] = False  # 5 + 9 = 14 leaves the left image
    expected_right[7] = False  # 7 + 2 = 9 -> D^l = 6 disagrees
    assert m_right[0, 0, 1].tolist() == expected_right


def test_threshold_is_strict_and_no_gradient_flows():
    d_left = torch.full((1, 1, 1, 6), 1.0, requires_grad=True)
    d_right = torch.full((1, 1, 1, 6), 3.0, requires_grad=True)
    m_left, m_right = occlusion_mask(d_left, d_right, threshold_px=2.0)
    assert not m_left.any() and not m_right.any()  # |1 - 3| = 2 is not < 2
    m_left, _ = occlusion_mask(d_left, d_right, threshold_px=2.5)
    assert m_left[0, 0, 0].tolist() == [False, True, True, True, True, True]
    assert not m_left.requires_grad
