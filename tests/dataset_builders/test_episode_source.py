"""Real expert rollouts in lerobot_matt/Tracking-v0: what is stored is what the env observed."""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np
import torch
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_matt._registration import GYM_ID
from lerobot_matt.dataset_builders.config import BuildConfig
from lerobot_matt.dataset_builders.experts import make_expert
from lerobot_matt.dataset_builders.experts.expert_view import ExpertView
from lerobot_matt.dataset_builders.features import OBS_EGO_MAP, OBS_TARGET_MASK, OBS_TARGETS, decode_ego_map
from lerobot_matt.dataset_builders.plan import make_plan
from lerobot_matt.dataset_builders.provenance import EPISODES_META, read_jsonl

from .conftest import load

STEPS = 12


def _replay(spec, max_steps: int) -> dict[str, list[np.ndarray]]:
    env = gym.make(GYM_ID, map="procedural", max_episode_steps=max_steps)
    obs, _ = env.reset(seed=spec.episode_seed, options={"map": f"procedural:{spec.map_seed}"})
    u = env.unwrapped
    expert = make_expert(spec.expert)
    expert.reset(u.occupancy, u.params, np.random.default_rng(spec.episode_seed))
    out: dict[str, list[np.ndarray]] = {"obs": [], "action": []}
    for _ in range(max_steps):
        action = expert.act(ExpertView.from_world_state(u.world_state))
        out["obs"].append(obs)
        out["action"].append(action)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    return out


def test_env_rollouts_are_stored_exactly(make_config: Callable[..., BuildConfig]) -> None:
    from lerobot_matt.dataset_builders.builder import build_dataset

    config = make_config("env", source="env", episodes=3, max_steps=STEPS, checkpoint_every=2)
    build_dataset(config, progress=False)
    ds = load(config.root)
    rows = read_jsonl(config.root / EPISODES_META)
    assert [r["source"] for r in rows] == ["env"] * 3
    assert all(r["env_params"]["n_slots"] == 6 and r["map_id"] for r in rows)
    offset = 0
    for spec, row in zip(make_plan(config), rows, strict=True):
        expected = _replay(spec, STEPS)
        assert row["length"] == len(expected["action"])
        for t, obs in enumerate(expected["obs"]):
            item = ds[offset + t]
            assert item["task"] == spec.task
            assert torch.equal(item[OBS_STATE], torch.from_numpy(obs["agent_pos"]))
            assert torch.equal(item[OBS_TARGETS], torch.from_numpy(obs["targets"]))
            assert torch.equal(item[OBS_TARGET_MASK], torch.from_numpy(obs["target_mask"]))
            assert torch.equal(decode_ego_map(item[OBS_EGO_MAP]), torch.from_numpy(obs["ego_map"]))
            assert torch.equal(item[ACTION], torch.from_numpy(expected["action"][t]))
        offset += row["length"]
    assert offset == len(ds)
