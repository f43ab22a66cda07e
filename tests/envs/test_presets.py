from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from lerobot_matt.envs.presets import REFERENCE_EVAL_SEEDS, make_params
from lerobot_matt.envs.tracking_env import TrackingEnv

# Spawns of the released evaluation episodes on evaluation_map.png.
REFERENCE_SPAWNS = {
    57: ((101, 269, -0.5202), [(250, 79), (932, 149), (579, 502)]),
    58: ((875, 96, -0.7042), [(276, 314), (1036, 329), (748, 347), (861, 343), (104, 171), (131, 427)]),
    59: ((625, 229, -2.2669), [(214, 292), (557, 240), (166, 353), (361, 185)]),
    60: ((742, 394, -1.1363), [(197, 440), (916, 459), (416, 59)]),
    61: ((382, 67, -2.1882), [(291, 229), (921, 467), (455, 431)]),
    62: ((506, 118, -1.8563), [(892, 229), (155, 504), (743, 43)]),
    63: ((595, 286, 2.4128), [(128, 262), (732, 193), (679, 498), (882, 95)]),
    64: ((716, 180, 0.9368), [(1002, 438), (414, 68), (324, 196), (209, 231), (903, 256)]),
    65: ((632, 208, -1.3310), [(277, 331), (878, 179), (141, 353), (105, 167), (589, 481), (644, 425)]),
    66: ((409, 367, 2.0279), [(658, 262), (161, 330), (659, 425)]),
    67: ((257, 238, -1.9651), [(238, 452), (457, 77), (584, 498), (43, 491), (756, 302)]),
    68: ((658, 509, -0.1542), [(920, 255), (102, 238), (775, 421), (95, 410), (470, 444), (861, 366)]),
    69: ((340, 450, -2.1772), [(822, 366), (773, 189), (896, 198), (904, 400)]),
    70: ((1001, 436, -0.5598), [(326, 502), (269, 293), (710, 316)]),
    71: ((996, 377, 0.9620), [(451, 301), (330, 408), (758, 229), (588, 51), (153, 181), (133, 275)]),
    72: ((401, 167, -0.1478), [(812, 327), (292, 410), (1013, 38), (1007, 213)]),
    73: ((928, 336, 0.4584), [(448, 192), (599, 240), (32, 133)]),
    74: ((290, 252, -2.5452), [(919, 426), (290, 163), (712, 254), (783, 190), (1009, 475), (181, 498)]),
    75: ((905, 352, -0.1020), [(467, 242), (421, 174), (681, 450), (1012, 353)]),
    76: ((805, 452, 2.1708), [(741, 460), (1017, 371), (585, 428)]),
}


SHARED_MAPS = Path(__file__).resolve().parents[2] / ".." / "shared" / "maps"


@pytest.fixture(scope="module")
def reference_env():
    path = SHARED_MAPS / "evaluation_map.png"
    if not path.is_file():
        pytest.skip(f"the paper maps are not available at {SHARED_MAPS}")
    return TrackingEnv(map=str(path), preset="reference")


def test_reference_spawns_match_the_released_episodes(reference_env) -> None:
    assert tuple(REFERENCE_SPAWNS) == REFERENCE_EVAL_SEEDS
    total = 0
    for seed, ((rx, ry, rth), targets) in REFERENCE_SPAWNS.items():
        reference_env.reset(seed=seed)
        s = reference_env.world_state
        assert (s.pose[0], s.pose[1]) == (rx, ry), seed
        assert s.pose[2] == pytest.approx(rth, abs=5e-5), seed
        assert s.target_pos.tolist() == [list(map(float, t)) for t in targets], seed
        total += s.n_targets
    assert total == 84


def test_reference_target_motion_follows_the_rng_protocol(reference_env) -> None:
    """Released protocol: target i walks with default_rng(SeedSequence(seed).spawn(3)[2].spawn(n)[i]),
    float32 state, normal(0, [0.8, 1.2, 0]) per step, clipped, reverted on obstacles."""
    seed = 65
    reference_env.reset(seed=seed)
    s = reference_env.world_state
    free = reference_env.occupancy.free
    h, w = free.shape
    n = s.n_targets
    rngs = [np.random.default_rng(c) for c in np.random.SeedSequence(seed).spawn(3)[2].spawn(n)]
    poses = [np.array([x, y, 0.0], dtype=np.float32) for x, y in s.target_pos]
    rng_policy = np.random.default_rng(0)
    for _ in range(300):
        reference_env.step(rng_policy.uniform(-1, 1, 2).astype(np.float32))
        for k in range(n):
            old = poses[k].copy()
            poses[k] += rngs[k].normal(0, [0.8, 1.2, 0.0], size=3).astype(np.float32)
            poses[k][0] = np.clip(poses[k][0], 0, w - 1)
            poses[k][1] = np.clip(poses[k][1], 0, h - 1)
            if not free[round(float(poses[k][1])), round(float(poses[k][0]))]:
                poses[k] = old
        np.testing.assert_array_equal(s.target_pos, np.array([p[:2] for p in poses], dtype=np.float64))


def test_reference_first_step_kalman(reference_env) -> None:
    reference_env.reset(seed=57)
    s = reference_env.world_state
    np.testing.assert_array_equal(s.mu, np.tile([555.5, 272.5], (6, 1)))
    reference_env.step(np.zeros(2, np.float32))
    undetected = ~s.detected_now
    np.testing.assert_array_equal(s.cov[undetected, 0, 0], 90090.0)
    np.testing.assert_array_equal(s.cov[undetected, 1, 1], 40040.0)


def test_presets_differ_where_paper_and_code_differ() -> None:
    paper, ref = make_params("paper"), make_params("reference")
    assert (paper.agent.momentum, paper.agent.heading_smoothing, paper.agent.collision_mode) == (
        0,
        1,
        "terminate",
    )
    assert (ref.agent.momentum, ref.agent.heading_smoothing, ref.agent.collision_mode) == (0.5, 0.3, "freeze")
    assert paper.targets.random_sigma and not ref.targets.random_sigma
    assert paper.targets.measurement_noise_std == 0.05 and ref.targets.measurement_noise_std == 0.0
    assert paper.kalman == ref.kalman and paper.kalman.process_noise == (90.0, 40.0)
    assert math.isclose(paper.kalman.measurement_noise, 0.25)
    with pytest.raises(ValueError, match="preset"):
        make_params("other")
