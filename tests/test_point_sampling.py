"""Points drawn from GradCAM++ maps: cell frequencies follow the map, coordinates cover the cell."""

import torch
from lerobot_policy_point_bc.point import sample_points


def cells_of(points: torch.Tensor, height: int, width: int) -> torch.Tensor:
    """(..., 2) points in [-1, 1] as (x, y) -> flat cell index row * width + col."""
    col = ((points[..., 0] + 1) / 2 * width).floor().long().clamp(0, width - 1)
    row = ((points[..., 1] + 1) / 2 * height).floor().long().clamp(0, height - 1)
    return row * width + col


def test_cell_frequencies_match_a_planted_map():
    torch.manual_seed(0)
    planted = torch.zeros(3, 4)  # not square, so rows and columns cannot be swapped unnoticed
    planted[0, 0], planted[0, 3], planted[2, 1], planted[1, 2] = 0.1, 0.2, 0.3, 0.4
    n = 40_000
    points = sample_points(planted[None], n)  # (1, n, 2)
    assert points.shape == (1, n, 2)
    freq = torch.bincount(cells_of(points[0], 3, 4), minlength=12).float() / n
    assert torch.allclose(freq, planted.flatten() / planted.sum(), atol=0.01)


def test_points_fill_the_chosen_cell_and_stay_in_range():
    torch.manual_seed(1)
    one_hot = torch.zeros(2, 8, 8)
    one_hot[0, 2, 5] = 1.0  # row 2, column 5
    one_hot[1, 7, 0] = 1.0
    points = sample_points(one_hot, 5_000)
    assert points.min() >= -1 and points.max() <= 1
    x, y = points[0, :, 0], points[0, :, 1]
    # column 5 of 8 spans x in [0.25, 0.5]; row 2 spans y in [-0.5, -0.25]: jitter covers the whole cell
    assert 0.25 <= x.min() < 0.26 and 0.49 < x.max() <= 0.5
    assert -0.5 <= y.min() < -0.49 and -0.26 < y.max() <= -0.25
    assert (cells_of(points[1], 8, 8) == 7 * 8 + 0).all()


def test_temperature_sharpens_and_empty_maps_are_uniform():
    torch.manual_seed(2)
    ramp = torch.tensor([[0.25, 0.5], [0.75, 1.0]])[None]
    share_of_max = []
    for temperature in (1.0, 0.25):
        cells = cells_of(sample_points(ramp, 20_000, temperature)[0], 2, 2)
        share_of_max.append((cells == 3).float().mean().item())
    assert abs(share_of_max[0] - 0.4) < 0.02  # 1.0 / (0.25 + 0.5 + 0.75 + 1.0)
    assert share_of_max[1] > 0.65  # 1 / (1 + 0.75^4 + 0.5^4 + 0.25^4) = 0.72
    cells = cells_of(sample_points(torch.zeros(1, 2, 2), 20_000)[0], 2, 2)
    freq = torch.bincount(cells, minlength=4) / 20_000
    assert torch.allclose(freq, torch.full((4,), 0.25), atol=0.02)
