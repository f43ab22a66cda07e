"""Map loaders: grayscale PNG (and its writer), HouseExpo JSON, procedural families, and ``load_map(spec)``
dispatching on a spec of the one grammar in ``map_spec``."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

from lerobot_matt.envs.world.floorplan import FloorPlanParams, floor_plan_layout
from lerobot_matt.envs.world.map_spec import parse_map_spec
from lerobot_matt.envs.world.occupancy import MAX_MAP_SIDE_PX, OccupancyMap
from lerobot_matt.envs.world.plan_families import generate_family
from lerobot_matt.envs.world.raster import fill_polygon

PROCEDURAL = "procedural"
FREE_GREY, OBSTACLE_GREY = 255, 0


def load_png(path: str | Path, threshold: int = 127) -> OccupancyMap:
    """Grayscale image -> map: a pixel is free iff its grey level is > ``threshold`` (like the reference's
    ``cv2.threshold(127, BINARY)``). Reads 0/255 maps as well as grey-level ones (e.g. obstacles 127,
    free 195); colour images are converted to grey first."""
    if isinstance(threshold, bool) or not isinstance(threshold, int | np.integer) or not 0 <= threshold < 255:
        raise ValueError(f"threshold must be an int in [0, 255), got {threshold!r}")
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"map path {str(path)!r} does not exist or is not a file")
    try:
        with Image.open(p) as im:
            im.load()
            grey = np.asarray(im.convert("L"))
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as e:
        raise ValueError(f"map path {str(path)!r} is not a readable image: {e}") from e
    return OccupancyMap(free=grey > threshold, name=p.stem)


def save_png(occ: OccupancyMap, path: str | Path) -> Path:
    """Write ``occ`` as an 8-bit grey-level PNG (free 255, obstacle 0) that ``load_png`` reads back
    exactly. Returns the path."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    grey = np.where(occ.free, FREE_GREY, OBSTACLE_GREY).astype(np.uint8)
    Image.fromarray(grey, mode="L").save(p)
    return p


def load_houseexpo_json(
    path: str | Path, pixels_per_meter: float = 20.0, margin_px: int = 25, wall_px: int = 3
) -> OccupancyMap:
    """HouseExpo JSON -> map: the ``verts`` outline [m] relative to ``bbox.min`` is filled as free space
    at ``pixels_per_meter``, surrounded by ``margin_px`` of obstacle, and its outline is thickened to
    ``wall_px`` so that rays and footprints cannot slip through a 1-px diagonal wall."""
    if (
        not isinstance(pixels_per_meter, int | float)
        or not math.isfinite(pixels_per_meter)
        or pixels_per_meter <= 0
    ):
        raise ValueError(f"pixels_per_meter must be a finite number > 0, got {pixels_per_meter!r}")
    if isinstance(margin_px, bool) or not isinstance(margin_px, int) or margin_px < 1:
        raise ValueError(f"margin_px must be an int >= 1, got {margin_px!r}")
    if isinstance(wall_px, bool) or not isinstance(wall_px, int) or wall_px < 0:
        raise ValueError(f"wall_px must be an int >= 0, got {wall_px!r}")
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"map path {str(path)!r} does not exist or is not a file")
    try:
        data = json.loads(p.read_text())
        verts = np.asarray(data["verts"], dtype=np.float64)
        lo = np.asarray(data["bbox"]["min"], dtype=np.float64)
        hi = np.asarray(data["bbox"]["max"], dtype=np.float64)
    except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError, ValueError) as e:
        raise ValueError(
            f"map path {str(path)!r} is not a HouseExpo JSON (verts, bbox.min, bbox.max): {e}"
        ) from e
    if verts.ndim != 2 or verts.shape[0] < 3 or verts.shape[1] != 2 or lo.shape != (2,) or hi.shape != (2,):
        raise ValueError(f"map path {str(path)!r}: verts must be (V >= 3, 2) and bbox corners (2,)")
    if not (
        np.all(np.isfinite(verts)) and np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi > lo)
    ):
        raise ValueError(
            f"map path {str(path)!r}: non-finite coordinates or empty bbox {lo.tolist()}..{hi.tolist()}"
        )
    size = np.ceil((hi - lo) * pixels_per_meter).astype(int) + 2 * margin_px + 1
    if size.max() > MAX_MAP_SIDE_PX:
        raise ValueError(
            f"pixels_per_meter = {pixels_per_meter!r} gives a {size.tolist()} px map, over {MAX_MAP_SIDE_PX}"
        )
    px = (verts - lo) * pixels_per_meter + margin_px
    free = fill_polygon(px, 0, 0, int(size[0]), int(size[1]))
    if wall_px > 0:
        free &= ~_outline(px, free.shape, wall_px)
    return OccupancyMap(free=free, name=p.stem)


def _outline(px: np.ndarray, shape: tuple[int, int], wall_px: int) -> np.ndarray:
    """Cells within ``wall_px / 2`` of the closed polyline ``px`` (sampled at 0.25 px)."""
    mask = np.zeros(shape, dtype=bool)
    a, b = px, np.roll(px, -1, axis=0)
    half = wall_px / 2
    offs = np.arange(-math.ceil(half), math.ceil(half) + 1)
    ox, oy = np.meshgrid(offs, offs)
    keep = ox**2 + oy**2 <= half**2 + 0.5
    ox, oy = ox[keep], oy[keep]
    for p0, p1 in zip(a, b, strict=True):
        n = max(2, math.ceil(4 * float(np.hypot(*(p1 - p0)))) + 1)
        t = np.linspace(0.0, 1.0, n)[:, None]
        pts = np.rint(p0 + t * (p1 - p0)).astype(np.int64)
        cx = (pts[:, 0:1] + ox[None]).ravel()
        cy = (pts[:, 1:2] + oy[None]).ravel()
        ok = (cx >= 0) & (cx < shape[1]) & (cy >= 0) & (cy < shape[0])
        mask[cy[ok], cx[ok]] = True
    return mask


def load_map(
    spec: str,
    rng: np.random.Generator | None = None,
    floor_plan: FloorPlanParams | None = None,
    threshold: int = 127,
    pixels_per_meter: float = 20.0,
) -> OccupancyMap:
    """Load a map from a spec (grammar in ``map_spec``): a ``.png`` path, a ``.json`` (HouseExpo) path,
    ``FAMILY:SEED``, or a bare ``FAMILY`` (then ``rng`` is required and draws the plan's seed).

    A generated plan is named by its fixed spec ``FAMILY:SEED``, so it can be regenerated on its own.
    ``floor_plan``, when given, replaces the family's generator parameters (custom room layouts).
    """
    ms = parse_map_spec(spec)
    if ms.path is not None:
        if ms.path.suffix.lower() == ".png":
            return load_png(ms.path, threshold=threshold)
        return load_houseexpo_json(ms.path, pixels_per_meter=pixels_per_meter)
    family, seed = str(ms.family), ms.seed
    if seed is None:
        if rng is None:
            raise ValueError(
                f"map spec {spec!r} draws a new plan per episode and needs an rng (or use '{family}:SEED')"
            )
        seed = int(rng.integers(0, 2**32))
    if floor_plan is not None:
        free = floor_plan_layout(np.random.default_rng(seed), floor_plan)[0]
    else:
        free = generate_family(family, seed)
    return OccupancyMap(free=free, name=f"{family}:{seed}")
