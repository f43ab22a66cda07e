from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

from lerobot_matt.envs.presets import make_params
from lerobot_matt.envs.world import WorldParams, fill_polygon, reset_world, step_world


@pytest.fixture
def scene(make_box_map):
    occ = make_box_map(width=600, height=400)
    params = make_params("reference")
    state = reset_world(occ, params, 0, robot_xy=(100.0, 200.0), robot_th=0.0, targets_xy=[[200.0, 200.0]])
    return occ, params, state


def test_detect_lose_and_redetect(scene) -> None:
    occ, params, s = scene
    assert s.n_targets == 1 and not s.detected.any()  # no measurement at reset (reference)
    step_world(s, np.zeros(2), occ, params)
    assert s.detected_now[0] and s.detected[0] and s.ever_detected[0] and s.last_detection_step[0] == 1
    assert np.allclose(s.mu[0], s.target_pos[0], atol=0.1) and s.cov[0, 0, 0] < 1.0
    # Target leaves the FoV while its estimate stays inside it: I- (lost), removed from I^(D).
    s.target_pos = np.array([[500.0, 350.0]])
    step_world(s, np.zeros(2), occ, params)
    assert s.lost_now[0] and not s.detected[0] and not s.detected_now[0]
    step_world(s, np.zeros(2), occ, params)
    assert not s.lost_now[0] and not s.detected[0]  # lost stays out until re-detected
    s.target_pos = np.array([[210.0, 190.0]])
    step_world(s, np.zeros(2), occ, params)
    assert s.detected_now[0] and s.detected[0] and s.last_detection_step[0] == 4


def test_detected_target_out_of_sight_with_estimate_outside_fov_stays_detected(scene) -> None:
    occ, params, s = scene
    step_world(s, np.zeros(2), occ, params)
    s.pose = np.array([100.0, 200.0, np.pi])  # look away: neither target nor estimate in the FoV
    step_world(s, np.zeros(2), occ, params)
    assert s.detected[0] and not s.detected_now[0] and not s.lost_now[0]
    assert s.cov[0, 0, 0] > 90  # predicted without update


def test_bookkeeping_is_consistent(make_box_map) -> None:
    occ = make_box_map(width=500, height=400, walls=((250, 0, 260, 250),))
    params = WorldParams()
    s = reset_world(occ, params, 3)
    rng = np.random.default_rng(0)
    for _ in range(150):
        step_world(s, rng.uniform(-10, 10, 2), occ, params)
    hist = np.bincount(s.visits.ravel(), minlength=s.visit_hist.size)
    np.testing.assert_array_equal(s.visit_hist[1:], hist[1 : s.visit_hist.size])
    assert s.known_count == s.known.sum() and not (s.known & ~occ.free).any()
    full = fill_polygon(s.fov_polygon, 0, 0, occ.width, occ.height)
    np.testing.assert_array_equal(s.fov_mask, full)
    assert (s.visits > 0).sum() >= s.known.sum()
    # The padding stays zero.
    p = s.pad
    assert not s.known_padded[:p].any() and not s.fov_padded[:, :p].any() and not s.visits_padded[-p:].any()


def test_freeze_and_terminate(make_box_map) -> None:
    occ = make_box_map(width=300, height=300)
    freeze = make_params("reference")
    s = reset_world(occ, freeze, 0, robot_xy=(20.0, 150.0), robot_th=np.pi, num_targets=0)
    for _ in range(5):
        step_world(s, np.array([-10.0, 0.0]), occ, freeze)
    assert s.frozen
    frozen_pose = s.pose.copy()
    step_world(s, np.array([10.0, 0.0]), occ, freeze)
    np.testing.assert_array_equal(s.pose, frozen_pose)
    term = make_params("paper")
    s = reset_world(occ, term, 0, robot_xy=(16.0, 150.0), robot_th=np.pi, num_targets=0)
    assert step_world(s, np.array([-10.0, 0.0]), occ, term).terminated


def test_same_seed_same_episode_and_state_copies(make_box_map) -> None:
    occ = make_box_map(width=500, height=400)
    params = make_params("paper")
    a, b = reset_world(occ, params, 9), reset_world(occ, params, 9)
    rng = np.random.default_rng(1)
    for i in range(60):
        act = rng.uniform(-10, 10, 2)
        step_world(a, act, occ, params)
        step_world(b, act, occ, params)
        if i == 30:
            copies = [copy.deepcopy(a), pickle.loads(pickle.dumps(a))]
            twin = copy.deepcopy(a)
    np.testing.assert_array_equal(a.target_pos, b.target_pos)
    np.testing.assert_array_equal(a.mu, b.mu)
    np.testing.assert_array_equal(a.visits, b.visits)
    # Copies continue identically (the contract views into the padded arrays survive copying).
    rng = np.random.default_rng(2)
    for _ in range(10):
        act = rng.uniform(-10, 10, 2)
        for e in (*copies, twin):
            step_world(e, act, occ, params)
    for e in copies:
        np.testing.assert_array_equal(e.known, twin.known)
        np.testing.assert_array_equal(e.visits, twin.visits)
        np.testing.assert_array_equal(e.target_pos, twin.target_pos)
        assert np.shares_memory(e.known, e.known_padded)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"robot_xy": (5.0, 5.0)}, "robot_xy"),
        ({"robot_xy": (np.nan, 5.0)}, "robot_xy"),
        ({"robot_xy": (1.0, 2.0, 3.0)}, "robot_xy"),
        ({"targets_xy": [[1.0, 1.0]]}, r"targets_xy\[0\]"),
        ({"targets_xy": [[100.0, 100.0]] * 7}, "n_slots"),
        ({"num_targets": 7}, "num_targets"),
        ({"num_targets": -1}, "num_targets"),
        ({"num_targets": 2, "targets_xy": [[100.0, 100.0]]}, "disagrees"),
        ({"robot_th": float("inf")}, "robot_th"),
    ],
)
def test_bad_overrides(make_box_map, kwargs: dict, match: str) -> None:
    occ = make_box_map(width=300, height=300)
    with pytest.raises(ValueError, match=match):
        reset_world(occ, WorldParams(), 0, **kwargs)
