import math

import pytest
import torch

from lerobot_matt.policies.matt_diff.encoders.clearance import clearance_scan

S = 128
SECTORS = 16
RANGE = 20


def free_map(batch: int = 1) -> torch.Tensor:
    """All cells known-free: (B, 4, S, S)."""
    m = torch.zeros(batch, 4, S, S)
    m[:, 0] = 1.0
    return m


def wall_ahead(distance_cells: int) -> torch.Tensor:
    """A wall across the whole map, ``distance_cells`` columns ahead of the agent (heading = +column)."""
    m = free_map()
    m[:, :, :, S // 2 + distance_cells :] = 0.0
    return m


def test_free_map_is_all_clear() -> None:
    assert torch.equal(clearance_scan(free_map(2), SECTORS, RANGE), torch.ones(2, SECTORS))


def test_off_map_everywhere_is_no_clearance() -> None:
    out = clearance_scan(torch.zeros(1, 4, S, S), SECTORS, RANGE)
    # The four cells around the agent are half a cell diagonal away; every sector holds a cell centre
    # within three cells.
    assert out.min().item() == pytest.approx(math.hypot(0.5, 0.5) / RANGE)
    assert torch.all(out < 3.0 / RANGE)


def test_wall_ahead_shows_in_the_forward_sectors_only() -> None:
    out = clearance_scan(wall_ahead(6), SECTORS, RANGE)[0]
    # Nearest wall cell centre: 6.5 cells along the heading, half a cell across.
    ahead = math.hypot(6.5, 0.5) / RANGE
    assert out[0] == pytest.approx(ahead) and out[-1] == pytest.approx(ahead)
    # The wall is within range only in the sectors within 90 degrees of the heading (0-3 and 12-15).
    assert torch.all(out[4:12] == 1.0)
    assert torch.all(out[[0, 1, 2, 3, 12, 13, 14, 15]] < 1.0)


def test_unknown_free_counts_as_free_and_uint8_codes_match_floats() -> None:
    m = free_map()
    m[:, 0, :, S // 2 :] = 0.0
    m[:, 1, :, S // 2 :] = 1.0  # free but not yet seen
    assert torch.equal(clearance_scan(m, SECTORS, RANGE), torch.ones(1, SECTORS))
    codes = (wall_ahead(3) * 255).to(torch.uint8)
    torch.testing.assert_close(
        clearance_scan(codes, SECTORS, RANGE), clearance_scan(wall_ahead(3), SECTORS, RANGE)
    )


def test_adding_obstacles_never_raises_a_value() -> None:
    gen = torch.Generator().manual_seed(0)
    m = free_map(4)
    before = clearance_scan(m, SECTORS, RANGE)
    for _ in range(5):
        blocked = torch.rand(4, S, S, generator=gen) < 0.01
        m[:, 0][blocked] = 0.0
        after = clearance_scan(m, SECTORS, RANGE)
        assert torch.all(after <= before) and torch.all((after >= 0) & (after <= 1))
        before = after


def test_obstacles_beyond_the_range_are_ignored() -> None:
    assert torch.equal(clearance_scan(wall_ahead(RANGE + 2), SECTORS, RANGE), torch.ones(1, SECTORS))
