from __future__ import annotations

import numpy as np
import pytest

from lerobot_matt.envs.world import AgentParams, TargetParams
from lerobot_matt.envs.world.targets import NOISE_BLOCK, TargetNoise, draw_sigmas, sample_spawn, step_targets


def _reference_walk(start: np.ndarray, sigma: tuple[float, float], seeds: list, free: np.ndarray, steps: int):
    """The released walk, plainly: float32 pose, normal(0, [sx, sy, 0], size=3) per step, clip, revert."""
    h, w = free.shape
    rngs = [np.random.default_rng(s) for s in seeds]
    poses = [np.array([x, y, 0.0], dtype=np.float32) for x, y in start]
    out = []
    for _ in range(steps):
        for k, rng in enumerate(rngs):
            old = poses[k].copy()
            poses[k] += rng.normal(0, [sigma[0], sigma[1], 0.0], size=3).astype(np.float32)
            poses[k][0] = np.clip(poses[k][0], 0, w - 1)
            poses[k][1] = np.clip(poses[k][1], 0, h - 1)
            cx, cy = round(float(poses[k][0])), round(float(poses[k][1]))
            if not free[cy, cx]:
                poses[k] = old
        out.append(np.array([p[:2] for p in poses], dtype=np.float64))
    return out


def test_predrawn_noise_equals_the_per_step_protocol(make_box_map) -> None:
    occ = make_box_map(width=120, height=90, walls=((60, 0, 64, 60),))
    seeds = np.random.SeedSequence(5).spawn(3)
    start = np.array([[58.0, 30.0], [70.0, 40.0], [20.0, 80.0]])
    ref = _reference_walk(start, (0.8, 1.2), seeds, occ.free, NOISE_BLOCK + 40)
    noise = TargetNoise.create([np.random.default_rng(s) for s in seeds], np.tile([0.8, 1.2], (3, 1)))
    pos = start.copy()
    for t in range(NOISE_BLOCK + 40):
        pos = step_targets(pos, noise, occ.free)
        np.testing.assert_array_equal(pos, ref[t])
    assert np.all(occ.free[np.rint(pos[:, 1]).astype(int), np.rint(pos[:, 0]).astype(int)])


def test_walls_block_and_map_bounds_clip(make_box_map) -> None:
    occ = make_box_map(width=60, height=60, border=0, walls=((30, 0, 60, 60),))
    noise = TargetNoise.create([np.random.default_rng(1)], np.array([[5.0, 5.0]]))
    pos = np.array([[28.0, 1.0]])
    for _ in range(500):
        pos = step_targets(pos, noise, occ.free)
        assert 0 <= pos[0, 1] <= 59 and round(pos[0, 0]) < 30


def test_sigmas_paper_and_reference() -> None:
    fixed = draw_sigmas(np.random.default_rng(0), 4, TargetParams(random_sigma=False))
    np.testing.assert_array_equal(fixed, np.tile([0.8, 1.2], (4, 1)))
    paper = draw_sigmas(np.random.default_rng(0), 4, TargetParams(random_sigma=True))
    assert np.all((paper >= 0.8) & (paper <= 1.2)) and np.all(paper == paper[0])


def test_spawn_respects_clearances_and_distances(make_box_map) -> None:
    occ = make_box_map(width=500, height=400)
    tp = TargetParams(min_targets=6, max_targets=6)
    for seed in range(5):
        s = sample_spawn(np.random.default_rng(seed), occ, AgentParams(), tp)
        rx, ry = int(s.robot[0]), int(s.robot[1])
        assert occ.dist[ry, rx] >= 8 and -np.pi <= s.robot[2] <= np.pi
        assert s.targets.shape == (6, 2)
        d_robot = np.hypot(*(s.targets - s.robot[:2]).T)
        assert np.all(d_robot >= 60)
        pair = np.hypot(*(s.targets[:, None] - s.targets[None]).transpose(2, 0, 1))
        assert np.all(pair[~np.eye(6, dtype=bool)] >= 40)


def test_spawn_without_room_raises(make_box_map) -> None:
    occ = make_box_map(width=40, height=40, border=15)  # 10 x 10 free cells: no clearance 8
    with pytest.raises(ValueError, match="no room for the robot"):
        sample_spawn(np.random.default_rng(0), occ, AgentParams(), TargetParams())


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"min_targets": 0}, "min_targets"),
        ({"max_targets": 2}, "max_targets"),
        ({"measurement_noise_std": -0.1}, "measurement_noise_std"),
        ({"sigma_high": 0.5}, "sigma_high"),
        ({"fixed_sigma": (1.0, -1.0)}, "fixed_sigma"),
        ({"spawn_tries": 0}, "spawn_tries"),
    ],
)
def test_target_params_validation(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        TargetParams(**kwargs)
