from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from lerobot_matt.envs.world import load_houseexpo_json, load_map, load_png


def _write_png(path: Path, grey: np.ndarray) -> Path:
    Image.fromarray(grey.astype(np.uint8), mode="L").save(path)
    return path


def test_png_binary_map(tmp_path: Path) -> None:
    grey = np.zeros((40, 60), dtype=np.uint8)
    grey[5:35, 5:55] = 255
    occ = load_png(_write_png(tmp_path / "m.png", grey))
    assert occ.free.shape == (40, 60) and occ.name == "m"
    np.testing.assert_array_equal(occ.free, grey == 255)


def test_png_grey_levels_obstacles_127_free_195(tmp_path: Path) -> None:
    grey = np.full((40, 60), 127, dtype=np.uint8)
    grey[5:35, 5:55] = 195
    occ = load_png(_write_png(tmp_path / "g.png", grey))
    np.testing.assert_array_equal(occ.free, grey == 195)
    with pytest.raises(ValueError, match="no free cell"):
        load_png(tmp_path / "g.png", threshold=200)


def test_png_colour_image_is_converted(tmp_path: Path) -> None:
    rgb = np.zeros((30, 30, 3), dtype=np.uint8)
    rgb[5:25, 5:25] = 255
    Image.fromarray(rgb, mode="RGB").save(tmp_path / "c.png")
    assert load_png(tmp_path / "c.png").free.sum() == 400


def test_paper_map_loads(shared_maps: Path) -> None:
    occ = load_png(shared_maps / "evaluation_map.png")
    assert (occ.width, occ.height) == (1111, 545)
    assert abs(occ.free.mean() - 0.840) < 0.005


@pytest.mark.parametrize(
    ("content", "match"),
    [(None, "does not exist"), (b"not a png at all", "not a readable image")],
)
def test_png_missing_or_corrupt(tmp_path: Path, content: bytes | None, match: str) -> None:
    path = tmp_path / "bad.png"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(ValueError, match=match):
        load_png(path)


@pytest.mark.parametrize("threshold", [-1, 255, 1.5, True])
def test_png_bad_threshold(tmp_path: Path, threshold: object) -> None:
    with pytest.raises(ValueError, match="threshold"):
        load_png(tmp_path / "x.png", threshold=threshold)  # type: ignore[arg-type]


def _houseexpo(tmp_path: Path, verts: list[list[float]], lo: list[float], hi: list[float]) -> Path:
    path = tmp_path / "house.json"
    path.write_text(json.dumps({"id": "house", "verts": verts, "bbox": {"min": lo, "max": hi}}))
    return path


def test_houseexpo_rectangle_scales_with_pixels_per_meter(tmp_path: Path) -> None:
    path = _houseexpo(tmp_path, [[1, 2], [11, 2], [11, 10], [1, 10]], [1, 2], [11, 10])
    occ = load_houseexpo_json(path, pixels_per_meter=20.0, margin_px=25, wall_px=0)
    assert (occ.width, occ.height) == (10 * 20 + 51, 8 * 20 + 51)
    # The 200 x 160 px rectangle from (25, 25), cell centres counted with the half-open crossing rule.
    assert occ.free.sum() == 200 * 160
    assert not occ.free[:25].any() and not occ.free[:, :25].any()
    walled = load_houseexpo_json(path, pixels_per_meter=20.0, wall_px=3)
    assert walled.free.sum() < occ.free.sum() and not walled.free[25:40, 26].any()
    big = load_houseexpo_json(path, pixels_per_meter=40.0, wall_px=0)
    assert big.free.sum() == 400 * 320


def test_houseexpo_l_shape(tmp_path: Path) -> None:
    path = _houseexpo(tmp_path, [[0, 0], [10, 0], [10, 5], [5, 5], [5, 10], [0, 10]], [0, 0], [10, 10])
    occ = load_houseexpo_json(path, pixels_per_meter=10.0, margin_px=5, wall_px=0)
    assert occ.free[10, 80] and occ.free[80, 10] and not occ.free[80, 80]


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("{not json", "not a HouseExpo JSON"),
        (json.dumps({"verts": [[0, 0], [1, 0], [1, 1]]}), "not a HouseExpo JSON"),
        (json.dumps({"verts": [[0, 0], [1, 0]], "bbox": {"min": [0, 0], "max": [1, 1]}}), "verts must be"),
        (
            json.dumps({"verts": [[0, 0], [1, 0], [1, 1]], "bbox": {"min": [0, 0], "max": [0, 1]}}),
            "empty bbox",
        ),
    ],
)
def test_houseexpo_corrupt(tmp_path: Path, text: str, match: str) -> None:
    path = tmp_path / "h.json"
    path.write_text(text)
    with pytest.raises(ValueError, match=match):
        load_houseexpo_json(path)


def test_houseexpo_bad_pixels_per_meter(tmp_path: Path) -> None:
    path = _houseexpo(tmp_path, [[0, 0], [10, 0], [10, 10]], [0, 0], [10, 10])
    for ppm in (0.0, -1.0, float("nan"), 1e6):
        with pytest.raises(ValueError, match="pixels_per_meter"):
            load_houseexpo_json(path, pixels_per_meter=ppm)


def test_load_map_dispatch(tmp_path: Path) -> None:
    grey = np.zeros((40, 60), dtype=np.uint8)
    grey[5:35, 5:55] = 255
    png = _write_png(tmp_path / "m.png", grey)
    assert load_map(str(png)).free.sum() == 30 * 50
    js = _houseexpo(tmp_path, [[0, 0], [10, 0], [10, 10], [0, 10]], [0, 0], [10, 10])
    assert load_map(str(js), pixels_per_meter=5.0).width == 50 + 51
    a, b = load_map("procedural:4"), load_map("procedural:4")
    np.testing.assert_array_equal(a.free, b.free)
    assert a.name == "procedural:4"
    rng = np.random.default_rng(0)
    assert load_map("procedural", rng=rng).free.any()


@pytest.mark.parametrize("spec", ["", "map.bmp", "procedural:x", "procedural:-1", "procedural"])
def test_load_map_bad_specs(spec: str) -> None:
    with pytest.raises(ValueError, match="spec"):
        load_map(spec)
