from collections.abc import Callable

import numpy as np
import pytest

from lerobot_matt.baselines.dqn_config import DqnConfig
from lerobot_matt.baselines.dqn_env import make_dqn_env


def _drive_into_a_wall(config: DqnConfig) -> list[tuple[float, dict]]:
    env = make_dqn_env(config, config.maps[0])
    env.reset(seed=4)
    steps = []
    for _ in range(200):  # straight to the right until the wall blocks the move a few times
        _, reward, term, trunc, info = env.step(15)  # (+10, +10)
        steps.append((float(reward), info))
        if sum(i["collided"] for _, i in steps) >= 3 or term or trunc:
            break
    return steps


def test_collision_penalty_applies_exactly_on_collisions(make_dqn_config: Callable[..., DqnConfig]) -> None:
    steps = _drive_into_a_wall(make_dqn_config(collision_penalty=2.5, max_episode_steps=400))
    assert any(info["collided"] for _, info in steps), "never hit a wall: the test did not bite"
    for reward, info in steps:
        expected = info["env_reward"] - (2.5 if info["collided"] else 0.0)
        assert reward == pytest.approx(expected)


def test_without_penalty_the_reward_is_the_envs(make_dqn_config: Callable[..., DqnConfig]) -> None:
    steps = _drive_into_a_wall(make_dqn_config(max_episode_steps=400))
    assert any(info["collided"] for _, info in steps)
    for reward, info in steps:
        assert "env_reward" not in info  # no shaping wrapper at all
        cov = info["cov"][info["detected"]]
        assert reward == pytest.approx(-0.1 * float(np.sum(np.log(np.linalg.det(cov)))) if len(cov) else 0.0)
