"""Seeded procedural floor plans: outer wall, rooms from a binary space partition, internal walls with
doorways, optional corridors (two parallel walls with doors). Every split wall gets at least one door
and no later wall may end inside a door, so the free space is one connected region (a tree of rooms,
plus loops from optional second doors)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_matt.envs.world import validation as check
from lerobot_matt.envs.world.occupancy import MAX_MAP_SIDE_PX, OccupancyMap


@dataclass(frozen=True)
class FloorPlanParams:
    """Procedural floor plan (the defaults mimic the paper's maps: ~25 px border, ~10 px walls, doors
    70-100 px, 500-1300 px sides, no corridors).

    Attributes:
        min_side, max_side: width and height are drawn uniformly from this range [px].
        outer_wall_px, wall_px: thickness of the border and of the internal walls.
        door_min_px, door_max_px: doorway width range.
        min_room_px: no room side gets shorter than this.
        max_room_px: rooms with a side longer than this are split further.
        second_door_prob: probability that a long wall gets a second doorway.
        corridor_prob: probability that a split becomes a corridor (two parallel walls, each with its
            doors) instead of a single wall; 0 draws nothing, so corridor-free plans keep their stream.
        corridor_min_px, corridor_max_px: free width range of a corridor.
    """

    min_side: int = 500
    max_side: int = 1300
    outer_wall_px: int = 25
    wall_px: int = 10
    door_min_px: int = 70
    door_max_px: int = 100
    min_room_px: int = 150
    max_room_px: int = 420
    second_door_prob: float = 0.3
    corridor_prob: float = 0.0
    corridor_min_px: int = 20
    corridor_max_px: int = 40

    def __post_init__(self) -> None:
        check.each_field(
            self,
            check.positive_int,
            "min_side",
            "max_side",
            "outer_wall_px",
            "wall_px",
            "door_min_px",
            "door_max_px",
            "min_room_px",
            "max_room_px",
            "corridor_min_px",
            "corridor_max_px",
        )
        if self.max_side < self.min_side or self.max_side > MAX_MAP_SIDE_PX:
            raise ValueError(
                f"FloorPlanParams.max_side must be in [min_side, {MAX_MAP_SIDE_PX}], got {self.max_side!r}"
            )
        if self.min_side <= 2 * self.outer_wall_px + self.min_room_px:
            raise ValueError(
                f"FloorPlanParams.min_side too small for the outer wall and a room, got {self.min_side!r}"
            )
        if self.door_max_px < self.door_min_px:
            raise ValueError(f"FloorPlanParams.door_max_px must be >= door_min_px, got {self.door_max_px!r}")
        if self.min_room_px < self.door_min_px + 20:
            raise ValueError(
                f"FloorPlanParams.min_room_px must be >= door_min_px + 20, got {self.min_room_px!r}"
            )
        if self.max_room_px < 2 * self.min_room_px + self.wall_px:
            raise ValueError(
                f"FloorPlanParams.max_room_px must be >= 2 * min_room_px + wall_px, got {self.max_room_px!r}"
            )
        check.each_field(self, check.probability, "second_door_prob", "corridor_prob")
        if self.corridor_max_px < self.corridor_min_px:
            raise ValueError(
                f"FloorPlanParams.corridor_max_px must be >= corridor_min_px, got {self.corridor_max_px!r}"
            )


# A doorway: (axis of the wall: 0 = vertical wall, 1 = horizontal; wall's fixed-coordinate range lo..hi;
# door span lo..hi along the wall).
_Door = tuple[int, int, int, int, int]


def _blocks_door(axis: int, pos: int, thick: int, lo: int, hi: int, doors: list[_Door], margin: int) -> bool:
    """Whether a new wall (axis, at pos..pos+thick, spanning lo..hi) would end inside a doorway of a
    perpendicular wall it touches."""
    for d_axis, w_lo, w_hi, d_lo, d_hi in doors:
        if d_axis == axis:
            continue
        touches = w_hi == lo or w_lo == hi
        if touches and pos < d_hi + margin and pos + thick > d_lo - margin:
            return True
    return False


def _doors_in_wall(
    rng: np.random.Generator,
    free: np.ndarray,
    axis: int,
    pos: int,
    s_lo: int,
    s_hi: int,
    p: FloorPlanParams,
    doors: list[_Door],
) -> None:
    """Cut one doorway (two on long walls, with ``second_door_prob``) into the wall at pos..pos+wall."""
    length = s_hi - s_lo
    n_doors = 2 if length >= 2 * (p.door_max_px + 40) and rng.random() < p.second_door_prob else 1
    seg = length // n_doors
    for i in range(n_doors):
        lo, hi = s_lo + i * seg, s_lo + (i + 1) * seg if i + 1 < n_doors else s_hi
        dw = int(rng.integers(p.door_min_px, min(p.door_max_px, hi - lo - 20) + 1))
        d0 = int(rng.integers(lo + 10, hi - 10 - dw + 1))
        if axis == 0:
            free[d0 : d0 + dw, pos : pos + p.wall_px] = True
        else:
            free[pos : pos + p.wall_px, d0 : d0 + dw] = True
        doors.append((axis, pos, pos + p.wall_px, d0, d0 + dw))


def _split(
    rng: np.random.Generator,
    free: np.ndarray,
    rect: tuple[int, int, int, int],
    p: FloorPlanParams,
    doors: list[_Door],
) -> None:
    x0, y0, x1, y1 = rect
    w, h = x1 - x0, y1 - y0
    can_x = w >= 2 * p.min_room_px + p.wall_px
    can_y = h >= 2 * p.min_room_px + p.wall_px
    want = (w > p.max_room_px and can_x) or (h > p.max_room_px and can_y)
    if not want:
        return
    axis = 0 if (can_x and (not can_y or w > h or (w == h and rng.random() < 0.5))) else 1
    a_lo, a_hi = (x0, x1) if axis == 0 else (y0, y1)
    s_lo, s_hi = (y0, y1) if axis == 0 else (x0, x1)
    # A corridor is a band wall | free | wall; a plain split is the same with a zero-width band.
    band = 0
    if p.corridor_prob > 0.0 and rng.random() < p.corridor_prob:
        cw = int(rng.integers(p.corridor_min_px, p.corridor_max_px + 1))
        if a_hi - a_lo >= 2 * p.min_room_px + 2 * p.wall_px + cw:
            band = p.wall_px + cw
    thick = p.wall_px + band
    for _ in range(20):
        pos = int(rng.integers(a_lo + p.min_room_px, a_hi - p.min_room_px - thick + 1))
        if not _blocks_door(axis, pos, thick, s_lo, s_hi, doors, margin=5):
            break
    else:
        return
    if axis == 0:
        free[y0:y1, pos : pos + thick] = False
        free[y0:y1, pos + p.wall_px : pos + band] = True
    else:
        free[pos : pos + thick, x0:x1] = False
        free[pos + p.wall_px : pos + band, x0:x1] = True
    _doors_in_wall(rng, free, axis, pos, s_lo, s_hi, p, doors)
    if band:
        _doors_in_wall(rng, free, axis, pos + band, s_lo, s_hi, p, doors)
    if axis == 0:
        _split(rng, free, (x0, y0, pos, y1), p, doors)
        _split(rng, free, (pos + thick, y0, x1, y1), p, doors)
    else:
        _split(rng, free, (x0, y0, x1, pos), p, doors)
        _split(rng, free, (x0, pos + thick, x1, y1), p, doors)


def floor_plan_layout(rng: np.random.Generator, params: FloorPlanParams) -> tuple[np.ndarray, list[_Door]]:
    """The free grid and the doorways ``(axis, wall_lo, wall_hi, door_lo, door_hi)`` of a random plan."""
    w = int(rng.integers(params.min_side, params.max_side + 1))
    h = int(rng.integers(params.min_side, params.max_side + 1))
    free = np.zeros((h, w), dtype=bool)
    b = params.outer_wall_px
    free[b : h - b, b : w - b] = True
    doors: list[_Door] = []
    _split(rng, free, (b, b, w - b, h - b), params, doors)
    return free, doors


def generate_floor_plan(rng: np.random.Generator, params: FloorPlanParams) -> OccupancyMap:
    """A random floor plan drawn from ``rng`` (same generator state -> same map)."""
    free, _ = floor_plan_layout(rng, params)
    return OccupancyMap(free=free, name="procedural")
