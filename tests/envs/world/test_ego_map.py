from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest

from lerobot_matt.envs.world import WorldParams, build_ego_map, reset_world, step_world, visit_scale
from lerobot_matt.envs.world.ego_map import ego_cell, in_ego_crop


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_visit_scale_equals_numpy_percentile(seed: int) -> None:
    v = np.random.default_rng(seed).integers(0, 40, size=5000)
    hist = np.bincount(v, minlength=64)
    expected = max(1.0, float(np.percentile(v[v > 0], 99)))
    assert visit_scale(hist, 99.0) == pytest.approx(expected, rel=1e-12)
    assert visit_scale(np.zeros(8, dtype=np.int64), 99.0) == 1.0


def _brute_force(state, occ, params) -> np.ndarray:
    """Per-cell Python version of the ego map (nearest world cell to each ego cell's block centre)."""
    n, c = params.ego.size, params.ego.px_per_cell
    x, y, th = state.pose
    scale = visit_scale(state.visit_hist, params.ego.visit_percentile)
    out = np.zeros((4, n, n), dtype=np.float32)
    for i in range(n):
        for j in range(n):
            du, dv = j * c + (c - 1) / 2 - n * c / 2, i * c + (c - 1) / 2 - n * c / 2
            wx = (
                round(
                    float(
                        np.float32(x + state.pad)
                        + np.float32(du) * np.float32(math.cos(th))
                        - np.float32(dv) * np.float32(math.sin(th))
                    )
                )
                - state.pad
            )
            wy = (
                round(
                    float(
                        np.float32(y + state.pad)
                        + np.float32(du) * np.float32(math.sin(th))
                        + np.float32(dv) * np.float32(math.cos(th))
                    )
                )
                - state.pad
            )
            if not (0 <= wx < occ.width and 0 <= wy < occ.height) or not occ.free[wy, wx]:
                continue
            out[0, i, j] = state.known[wy, wx]
            out[1, i, j] = not state.known[wy, wx]
            out[3, i, j] = state.fov_mask[wy, wx]
            out[2, i, j] = math.floor(min(state.visits[wy, wx] * (255.0 / scale), 255.0)) / 255.0
    return out


def test_ego_map_channels_and_rotation(make_box_map) -> None:
    occ = make_box_map(width=400, height=300, walls=((250, 0, 260, 300),))
    params = WorldParams()
    state = reset_world(occ, params, 0, robot_xy=(150.0, 150.0), robot_th=0.0, num_targets=0)
    for a in ([5.0, 0.0], [0.0, 5.0], [-5.0, 0.0], [3.0, -4.0]):
        step_world(state, np.array(a), occ, params)
    ego = build_ego_map(state, occ, params.ego)
    assert ego.shape == (4, 128, 128) and ego.dtype == np.float32
    assert ego.min() >= 0 and ego.max() <= 1
    for ch in (0, 1, 3):
        assert set(np.unique(ego[ch])) <= {0.0, 1.0}
    np.testing.assert_array_equal(np.round(ego[2] * 255) / np.float32(255), ego[2])
    assert ego[2].max() == 1.0 and (ego[3] > 0).any()
    # Known-free and unknown-free partition the free cells.
    assert np.all(ego[0] + ego[1] <= 1)


def test_ego_map_equals_brute_force(make_box_map) -> None:
    occ = make_box_map(width=400, height=300, walls=((250, 0, 260, 200),))
    params = WorldParams()
    state = reset_world(occ, params, 1, robot_xy=(200.0, 120.0), robot_th=0.4, num_targets=0)
    rng = np.random.default_rng(3)
    for _ in range(20):
        step_world(state, rng.uniform(-6, 6, 2), occ, params)
    np.testing.assert_array_equal(build_ego_map(state, occ, params.ego), _brute_force(state, occ, params))


def test_heading_points_to_plus_column(make_box_map) -> None:
    occ = make_box_map(width=400, height=400, walls=((240, 0, 250, 400),))
    params = WorldParams()
    for th, wall_side in ((0.0, "right"), (math.pi, "none")):
        state = reset_world(occ, params, 0, robot_xy=(200.0, 200.0), robot_th=th, num_targets=0)
        ego = build_ego_map(state, occ, params.ego)
        free = ego[0] + ego[1]
        # The wall 40-50 px ahead (th = 0) is 20-25 cells right of the centre column.
        wall_cols = np.flatnonzero(free[64] == 0)
        if wall_side == "right":
            assert np.any((wall_cols >= 64 + 19) & (wall_cols <= 64 + 25))
        # The FoV channel lies right of the centre (ahead of the agent).
        cols = np.nonzero(ego[3])[1]
        assert cols.min() >= 63


def test_ego_map_bytes_are_pinned(make_box_map) -> None:
    """The ego map of fixed states, byte for byte (sha256 taken before the ego geometry was factored
    out for ``ego_cell``): the refactoring changed no bit."""
    occ = make_box_map(width=400, height=300, walls=((250, 0, 260, 200), (60, 220, 140, 240)))
    params = WorldParams()
    digest = hashlib.sha256()
    for th in (0.0, 0.4, math.pi / 2, -2.5, math.pi - 1e-3, 3.0):
        state = reset_world(occ, params, 1, robot_xy=(200.0, 120.0), robot_th=th, num_targets=0)
        rng = np.random.default_rng(3)
        for _ in range(12):
            step_world(state, rng.uniform(-6, 6, 2), occ, params)
        digest.update(build_ego_map(state, occ, params.ego).tobytes())
    assert digest.hexdigest() == "9f3879d3aa355d85416da2dc718da45ebf822c52ecddef4625d6d9bdda9d6382"


@pytest.mark.parametrize("th", [0.0, 0.7, math.pi / 2, -2.2, math.pi])
def test_ego_cell_is_the_cell_that_samples_the_point(make_box_map, th: float) -> None:
    """Light one known world cell at a time: the ego cell that shows it is ``ego_cell`` of that point
    (the cell whose block holds it), and a shown point is ``in_ego_crop``."""
    occ = make_box_map(width=600, height=600)
    params = WorldParams()
    state = reset_world(occ, params, 0, robot_xy=(300.0, 290.0), robot_th=th, num_targets=0)
    p = state.pad
    rng = np.random.default_rng(round(100 * abs(th)))
    shown = 0
    for gx, gy in rng.integers(120, 480, size=(80, 2)):
        state.known_padded[:] = False
        state.known_padded[gy + p, gx + p] = True
        lit = np.argwhere(build_ego_map(state, occ, params.ego)[0] == 1.0)
        goal = np.array([gx, gy], dtype=np.float64)
        inside = bool(in_ego_crop(state.pose, goal, params.ego))
        assert lit.shape[0] <= 1
        if lit.shape[0]:
            shown += 1
            assert inside
            np.testing.assert_array_equal(ego_cell(state.pose, goal, params.ego), lit[0])
    assert shown >= 5
