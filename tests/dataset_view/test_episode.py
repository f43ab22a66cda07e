import gymnasium as gym
import numpy as np

from lerobot_matt.dataset_view.episode import true_target_tracks


def test_true_targets_do_not_depend_on_the_agent() -> None:
    from lerobot_matt._registration import GYM_ID, register_gym

    register_gym()
    provenance = {
        "env_kwargs": {"map": "procedural", "reset_options": {"map": "procedural:5"}},
        "episode_seed": 11,
    }
    env = gym.make(GYM_ID, map="procedural")
    _, info = env.reset(seed=11, options={"map": "procedural:5"})
    rng = np.random.default_rng(0)
    recorded = [info["target_pos"][info["target_exists"]]]
    for _ in range(14):  # random agent actions: the targets must move exactly as without them
        _, _, term, trunc, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        recorded.append(info["target_pos"][info["target_exists"]])
        if term or trunc:
            break
    env.close()
    free, tracks = true_target_tracks(provenance, len(recorded))
    assert free.dtype == bool and free.any()
    np.testing.assert_array_equal(tracks, np.stack(recorded))
