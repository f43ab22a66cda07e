"""The evaluation env: ``lerobot_matt/Tracking-v0`` on one map with the protocol's parameter preset."""

from __future__ import annotations

import gymnasium as gym

from lerobot_matt._registration import GYM_ID, register_gym
from lerobot_matt.envs.world import load_map
from lerobot_matt.evaluation.config import PROTOCOLS, EvaluationInputError


def make_eval_env(map_spec: str, protocol: str, max_steps: int) -> gym.Env:
    """Build the env; a map that does not load or an unknown protocol raise ``EvaluationInputError``.

    ``reference`` and ``paper`` are the presets of ``lerobot_matt.envs.presets`` (the protocol name is the
    preset name). A fixed map is required: ``procedural`` without a seed (a new plan per episode) is refused.
    """
    if protocol not in PROTOCOLS:
        raise EvaluationInputError(f"protocol must be one of {PROTOCOLS}, got {protocol!r}")
    try:
        occupancy = load_map(map_spec)
    except (ValueError, OSError) as exc:
        raise EvaluationInputError(f"map {map_spec!r} does not load: {exc}") from exc
    register_gym()
    env = gym.make(GYM_ID, map=occupancy, preset=protocol, max_episode_steps=max_steps)
    # gym.make consumes max_episode_steps for its TimeLimit; the env's own truncation counter must agree.
    env.unwrapped.max_episode_steps = max_steps  # type: ignore[attr-defined]
    return env
