"""Seeded maze-like lattice floor plans: square lattice cells, walls on the lattice lines, a randomised
depth-first spanning tree of openings plus a few extra ones (loops). Every corridor is one lattice cell
wide; openings (doors) may be narrower than the corridor. The spanning tree makes the free space one
connected region."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_matt.envs.world import validation as check
from lerobot_matt.envs.world.occupancy import MAX_MAP_SIDE_PX


@dataclass(frozen=True)
class MazeParams:
    """Lattice maze.

    Attributes:
        min_cells, max_cells: lattice cells per side, drawn uniformly per axis.
        pitch_min_px, pitch_max_px: lattice pitch [px] (one per plan); corridor width = pitch - wall_px.
        wall_px: thickness of the lattice walls (the outer wall too).
        door_min_px: narrowest opening between two cells (the widest is the corridor width).
        loop_prob: probability that a wall not on the spanning tree gets an opening as well.
    """

    min_cells: int = 8
    max_cells: int = 12
    pitch_min_px: int = 26
    pitch_max_px: int = 34
    wall_px: int = 6
    door_min_px: int = 16
    loop_prob: float = 0.15

    def __post_init__(self) -> None:
        check.each_field(
            self,
            check.positive_int,
            "min_cells",
            "max_cells",
            "pitch_min_px",
            "pitch_max_px",
            "wall_px",
            "door_min_px",
        )
        if self.min_cells < 2 or self.max_cells < self.min_cells:
            raise ValueError(f"MazeParams.max_cells must be >= min_cells >= 2, got {self.max_cells!r}")
        if self.pitch_max_px < self.pitch_min_px:
            raise ValueError(f"MazeParams.pitch_max_px must be >= pitch_min_px, got {self.pitch_max_px!r}")
        if self.door_min_px > self.pitch_min_px - self.wall_px:
            raise ValueError(
                f"MazeParams.door_min_px must be <= pitch_min_px - wall_px, got {self.door_min_px!r}"
            )
        if self.max_cells * self.pitch_max_px + self.wall_px > MAX_MAP_SIDE_PX:
            raise ValueError(f"MazeParams: max_cells * pitch_max_px exceeds {MAX_MAP_SIDE_PX} px")
        check.probability("MazeParams", "loop_prob", self.loop_prob)


def _open(
    rng: np.random.Generator,
    free: np.ndarray,
    a: tuple[int, int],
    b: tuple[int, int],
    pitch: int,
    p: MazeParams,
) -> None:
    """Cut an opening into the wall between lattice cells ``a`` and ``b`` (4-neighbours, (row, col))."""
    corridor = pitch - p.wall_px
    dw = int(rng.integers(p.door_min_px, corridor + 1))
    off = int(rng.integers(0, corridor - dw + 1))
    (r0, c0), (r1, _) = sorted((a, b))
    if r0 == r1:  # horizontal neighbours: the wall is vertical at x = (c0 + 1) * pitch
        y = r0 * pitch + p.wall_px + off
        x = (c0 + 1) * pitch
        free[y : y + dw, x : x + p.wall_px] = True
    else:
        x = c0 * pitch + p.wall_px + off
        y = (r0 + 1) * pitch
        free[y : y + p.wall_px, x : x + dw] = True


def maze_layout(rng: np.random.Generator, params: MazeParams) -> np.ndarray:
    """The free grid (H, W) of a random lattice maze."""
    p = params
    nx = int(rng.integers(p.min_cells, p.max_cells + 1))
    ny = int(rng.integers(p.min_cells, p.max_cells + 1))
    pitch = int(rng.integers(p.pitch_min_px, p.pitch_max_px + 1))
    free = np.zeros((ny * pitch + p.wall_px, nx * pitch + p.wall_px), dtype=bool)
    for r in range(ny):
        for c in range(nx):
            y, x = r * pitch + p.wall_px, c * pitch + p.wall_px
            free[y : (r + 1) * pitch, x : (c + 1) * pitch] = True
    seen = np.zeros((ny, nx), dtype=bool)
    start = (int(rng.integers(0, ny)), int(rng.integers(0, nx)))
    seen[start] = True
    stack = [start]
    tree: set[tuple[tuple[int, int], tuple[int, int]]] = set()
    while stack:
        r, c = stack[-1]
        nbrs = [
            (r + dr, c + dc)
            for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0))
            if 0 <= r + dr < ny and 0 <= c + dc < nx and not seen[r + dr, c + dc]
        ]
        if not nbrs:
            stack.pop()
            continue
        nxt = nbrs[int(rng.integers(0, len(nbrs)))]
        seen[nxt] = True
        _open(rng, free, (r, c), nxt, pitch, p)
        tree.add((min((r, c), nxt), max((r, c), nxt)))
        stack.append(nxt)
    for r in range(ny):
        for c in range(nx):
            for nb in ((r, c + 1), (r + 1, c)):
                if nb[0] < ny and nb[1] < nx and ((r, c), nb) not in tree and rng.random() < p.loop_prob:
                    _open(rng, free, (r, c), nb, pitch, p)
    return free
