"""Clearance scan: the distance to the nearest obstacle in each direction around the agent, read from the
current ego map (``MattDiffConfig.clearance_input``).

The map encoder pools the ego map and summarises it in tokens of several cells, which is right for where
to go but too coarse for how close the nearest wall is: the footprint clears a wall by a few px, less
than one token. This scan hands the U-Net that clearance directly. It reads nothing but the observation.

Geometry (see ``lerobot_matt.envs.world.ego_map``): the ego map is S x S cells centred on the agent and
rotated so the heading points along +column; cell (r, c) has its centre at (c + 1/2 - S/2, r + 1/2 - S/2)
cells (along, across the heading). An obstacle is a cell that is neither known-free (channel 0) nor
unknown-free (channel 1); off-map cells are obstacles too (0 in every channel).

Output (B, n_sectors) in [0, 1]: for each of ``n_sectors`` equal angular sectors (sector 0 starts at the
heading, counter-clockwise in (column, row) order), the distance of the nearest obstacle cell centre
within ``range_cells`` divided by ``range_cells``; 1 when the sector holds no obstacle within range.
Invariants: a pure function of the ego map; monotone (adding an obstacle never raises a value).
"""

from __future__ import annotations

import math
from functools import lru_cache

import torch
from torch import Tensor


def free_cells(ego_map: Tensor) -> Tensor:
    """ego_map (B, C, ...) (floats in [0, 1] or uint8 codes) -> (B, ...) bool: known-free or unknown-free.
    Every other cell (walls, off-map) is an obstacle; safe sampling uses the same definition."""
    return (ego_map[:, 0] > 0) | (ego_map[:, 1] > 0)


@lru_cache(maxsize=8)
def _scan_geometry(size: int, n_sectors: int, range_cells: int) -> tuple[slice, Tensor, Tensor, Tensor]:
    """The window of cells that can be in range, and per window cell (flattened row-major) its in-range
    mask, sector index and distance [cells]."""
    half = min(size // 2, range_cells + 1)
    lo, hi = size // 2 - half, size // 2 + half
    centres = torch.arange(lo, hi, dtype=torch.float32) + 0.5 - size / 2
    v, u = torch.meshgrid(centres, centres, indexing="ij")  # row -> across, column -> along the heading
    dist = torch.hypot(u, v).flatten()
    angle = torch.remainder(torch.atan2(v, u), 2 * math.pi).flatten()
    sector = (angle / (2 * math.pi) * n_sectors).long().clamp(max=n_sectors - 1)
    return slice(lo, hi), dist <= range_cells, sector, dist


def clearance_scan(ego_map: Tensor, n_sectors: int, range_cells: int) -> Tensor:
    """ego_map (B, C, S, S) (floats in [0, 1] or uint8 codes) -> (B, n_sectors) in [0, 1]."""
    b, _, size, _ = ego_map.shape
    window, in_range, sector, dist = _scan_geometry(size, n_sectors, range_cells)
    device = ego_map.device
    obstacle = ~free_cells(ego_map[:, :2, window, window])  # (B, W, W)
    obstacle = obstacle.flatten(1) & in_range.to(device)  # (B, W * W)
    far = torch.tensor(float(range_cells), device=device)
    d = torch.where(obstacle, dist.to(device), far)  # (B, W * W)
    out = torch.full((b, n_sectors), float(range_cells), device=device)
    out = out.scatter_reduce(1, sector.to(device).expand(b, -1), d, reduce="amin", include_self=True)
    return out / range_cells
