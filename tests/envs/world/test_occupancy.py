from __future__ import annotations

import pickle

import cv2
import numpy as np
import pytest

from lerobot_matt.envs.world import OccupancyMap, chamfer_distance, largest_component, load_png


def _cv2_dist(free: np.ndarray) -> np.ndarray:
    return cv2.distanceTransform(free.astype(np.uint8), cv2.DIST_L2, 5)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_chamfer_matches_opencv_on_random_grids(seed: int) -> None:
    free = np.random.default_rng(seed).random((90, 130)) > 0.2
    np.testing.assert_array_equal(chamfer_distance(free), _cv2_dist(free))


def test_chamfer_single_obstacle_values() -> None:
    free = np.ones((15, 15), dtype=bool)
    free[7, 7] = False
    d = chamfer_distance(free)
    assert d[7, 8] == 1.0 and d[8, 8] == np.float32(1.4) and d[8, 9] == np.float32(2.1969)
    assert d[7, 7] == 0.0


@pytest.mark.parametrize("name", ["evaluation_map", "train_map_0", "train_map_2"])
def test_chamfer_thresholds_match_opencv_on_paper_maps(shared_maps, name: str) -> None:
    free = load_png(shared_maps / f"{name}.png").free
    ours, ref = chamfer_distance(free), _cv2_dist(free)
    # A few cells differ by one float32 ulp (OpenCV rounds after every +1, we once per run); the
    # thresholds the spawn protocol uses are identical.
    np.testing.assert_allclose(ours, ref, rtol=1e-6, atol=0)
    for t in (3.0, 6.0, 8.0):
        np.testing.assert_array_equal(ours >= t, ref >= t)


def test_largest_component_matches_opencv() -> None:
    free = np.random.default_rng(5).random((120, 150)) > 0.45
    _n, labels = cv2.connectedComponents(free.astype(np.uint8), connectivity=4)
    sizes = np.bincount(labels[free])
    np.testing.assert_array_equal(largest_component(free), labels == np.argmax(sizes))


def test_spawn_mask_is_restricted_to_largest_component(make_box_map) -> None:
    occ = make_box_map(width=200, height=100, walls=((100, 0, 110, 100),))  # two rooms, left one larger
    occ_free = occ.free.copy()
    occ_free[10:90, 110:130] = False
    occ = OccupancyMap(free=occ_free)
    mask = occ.spawn_mask(3.0)
    assert mask[50, 50] and not mask[50, 150]
    assert not mask[50, 11] and mask[50, 12]  # dist 2 and 3 from the wall at x = 9


@pytest.mark.parametrize(
    ("free", "match"),
    [
        (np.zeros((20, 20), dtype=bool), "no free cell"),
        (np.ones((20,), dtype=bool), "2-D"),
        (np.ones((4, 20), dtype=bool), "sides"),
    ],
)
def test_occupancy_map_rejects_bad_grids(free: np.ndarray, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        OccupancyMap(free=free)


def test_occupancy_map_is_read_only_and_pickles(make_box_map) -> None:
    occ = make_box_map()
    with pytest.raises(ValueError):
        occ.free[0, 0] = True
    _ = occ.largest_component, occ.padded_free(5)
    back = pickle.loads(pickle.dumps(occ))
    np.testing.assert_array_equal(back.free, occ.free)
    np.testing.assert_array_equal(back.dist, occ.dist)
    np.testing.assert_array_equal(back.largest_component, occ.largest_component)
