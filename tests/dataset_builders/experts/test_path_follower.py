import numpy as np

from lerobot_matt.dataset_builders.experts.params import FollowerParams
from lerobot_matt.dataset_builders.experts.path_follower import PathFollower


def _simulate(follower: PathFollower, start: np.ndarray, steps: int, m: float = 0.5):
    pos, vel = start.astype(float), np.zeros(2)
    positions, actions, speeds = [pos.copy()], [], []
    for _ in range(steps):
        a, done = follower.act(pos, vel)
        actions.append(a)
        vel = m * vel + (1 - m) * a
        pos = pos + vel
        positions.append(pos.copy())
        speeds.append(np.hypot(*vel))
        if done:
            break
    return np.array(positions), np.array(actions), np.array(speeds)


def test_follows_l_path_to_the_end_within_bounds(make_grid) -> None:
    g = make_grid("open")
    f = PathFollower(g, FollowerParams(), momentum=0.5)
    path = np.array([[30.0, 30.0], [200.0, 30.0], [200.0, 130.0]])
    f.set_path(path)
    pos, act, speed = _simulate(f, path[0], 200)
    assert np.hypot(*(pos[-1] - path[-1])) <= FollowerParams().arrive_radius + 1.0
    assert np.abs(act).max() <= 10.0 + 1e-9
    # slows down for the 90 degree turn: slower near the corner than on the straight part
    d_corner = np.hypot(pos[1:, 0] - 200.0, pos[1:, 1] - 30.0)
    straight = speed[(pos[1:, 0] > 60) & (pos[1:, 0] < 140)]
    corner = speed[d_corner < 12]
    assert corner.size and straight.size and corner.min() < 0.8 * np.median(straight)
    # and stays close to the polyline
    assert f.distance_to_path < 15.0


def test_slower_near_walls(make_grid) -> None:
    g = make_grid("open")
    f = PathFollower(g, FollowerParams(), momentum=0.0)
    f.set_path(np.array([[30.0, 80.0], [200.0, 80.0]]))
    a_free, _ = f.act(np.array([30.0, 80.0]), np.zeros(2))
    f.set_path(np.array([[30.0, 13.0], [200.0, 13.0]]))  # 7 px from the wall band
    a_wall, _ = f.act(np.array([30.0, 13.0]), np.zeros(2))
    assert np.hypot(*a_wall) < np.hypot(*a_free)


def test_safety_filter_brakes_before_a_wall(make_grid) -> None:
    g = make_grid("open")
    f = PathFollower(g, FollowerParams(), momentum=0.5)
    pos, vel = np.array([14.0, 80.0]), np.array([-8.0, 0.0])  # rushing toward the left wall at x < 6
    a = f.safe(pos, vel, np.array([-10.0, 0.0]))
    nxt = pos + 0.5 * vel + 0.5 * a
    assert g.clearance_at(nxt) >= FollowerParams().safe_clearance or np.allclose(nxt, pos)
    assert f.safety_interventions == 1
