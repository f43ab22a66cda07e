"""Expert rollouts in ``lerobot_matt/Tracking-v0`` as ``DatasetEpisode``s (run inside worker processes).

One ``ExpertEpisodeSource`` lives in each worker: it owns the gym envs (one per map file, one for procedural
maps) and the experts (whose planning grids and OMPL planners are reused across episodes on one map).
OMPL objects are not picklable, so nothing here is ever sent between processes; only the finished
``DatasetEpisode`` (numpy arrays and plain dicts) travels back to the writer.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np

from lerobot_matt._registration import GYM_ID
from lerobot_matt.dataset_builders.config import PROCEDURAL, BuildConfig
from lerobot_matt.dataset_builders.dataset_episode import COLUMNS, DatasetEpisode, stack_frames
from lerobot_matt.dataset_builders.features import encode_ego_map
from lerobot_matt.dataset_builders.perturbation import (
    STOP_NORM,
    colliding_labels,
    make_repairs_safe,
    near_wall_start,
    plan_episode,
    repair_stop_labels,
)
from lerobot_matt.dataset_builders.plan import EpisodeSpec


def env_kwargs(config: BuildConfig, map_spec: str) -> dict[str, Any]:
    """``gymnasium.make`` keyword arguments of an episode (recorded in its provenance)."""
    return {"map": map_spec, "max_episode_steps": config.max_steps, **config.env_kwargs}


def env_params(config: BuildConfig) -> dict[str, Any]:
    """The resolved ``WorldParams`` of the build's env settings, as a dict (dataset-level provenance)."""
    env = gym.make(GYM_ID, **env_kwargs(config, PROCEDURAL))
    try:
        return dataclasses.asdict(env.unwrapped.params)  # type: ignore[attr-defined]
    finally:
        env.close()


class ExpertEpisodeSource:
    """Generates the episodes of one build, one at a time, in the calling process."""

    def __init__(self, config: BuildConfig) -> None:
        from lerobot_matt.dataset_builders.experts import make_expert  # OMPL: import in the worker

        self.config = config
        self._make_expert = make_expert
        self._envs: dict[str, gym.Env] = {}
        self._experts: dict[str, Any] = {}
        self._driver: Any = None

    def _env(self, map_spec: str) -> gym.Env:
        if map_spec not in self._envs:
            self._envs[map_spec] = gym.make(GYM_ID, **env_kwargs(self.config, map_spec))
        return self._envs[map_spec]

    def _expert(self, name: str) -> Any:
        if name not in self._experts:
            self._experts[name] = self._make_expert(name)
        return self._experts[name]

    def _policy_driver(self) -> Any:
        if self._driver is None:
            from lerobot_matt.dataset_builders.dagger import PolicyDriver  # torch: only for DAgger builds

            self._driver = PolicyDriver(self.config.dagger)
        return self._driver

    def generate(self, spec: EpisodeSpec) -> DatasetEpisode:
        from lerobot_matt.dataset_builders.experts.expert_view import ExpertView

        env = self._env(spec.map_spec)
        options: dict[str, Any] | None = (
            {"map": f"{PROCEDURAL}:{spec.map_seed}"} if spec.map_spec == PROCEDURAL else None
        )
        obs, _ = env.reset(seed=spec.episode_seed, options=options)
        u: Any = env.unwrapped
        perturb = plan_episode(self.config.perturbation, spec.episode_seed, spec.max_steps)
        start = None
        if perturb.near_wall_start:
            occ, agent = u.occupancy, u.params.agent
            start = near_wall_start(
                occ.free,
                occ.dist,
                occ.largest_component,
                agent.footprint_px,
                self.config.perturbation.near_wall_max_px,
                perturb.rng,
            )
            if start is not None:
                # Same seed and map, so the targets and the rest of the episode match the plain spawn.
                options = {**(options or {}), "robot_xy": start[0], "robot_th": start[1]}
                obs, _ = env.reset(seed=spec.episode_seed, options=options)
        expert = self._expert(spec.expert)
        expert.reset(u.occupancy, u.params, np.random.default_rng(spec.episode_seed))
        driver = self._policy_driver() if self.config.dagger.active else None
        if driver is not None:
            driver.reset(spec.episode_seed)
        cols: dict[str, list[np.ndarray]] = {k: [] for k in COLUMNS}
        states: list[tuple[np.ndarray, np.ndarray]] = []  # (pose, velocity) at each label
        end_reason = "max_steps"
        done = False
        collisions = 0
        for t in range(spec.max_steps):
            # DART / DAgger: the label is the expert's clean action for the state reached; the env
            # executes a perturbed one, or the policy's.
            action = np.asarray(expert.act(ExpertView.from_world_state(u.world_state)), dtype=np.float32)
            driven = action if driver is None else driver.act(obs, env, action)
            executed = np.clip(driven + perturb.noise[t], -1.0, 1.0).astype(np.float32)
            cols["state"].append(obs["agent_pos"])
            cols["targets"].append(obs["targets"])
            cols["mask"].append(obs["target_mask"])
            cols["ego"].append(encode_ego_map(obs["ego_map"]))
            cols["action"].append(action)
            states.append((u.world_state.pose.copy(), u.world_state.velocity.copy()))
            obs, reward, terminated, truncated, info = env.step(executed)
            cols["r"].append(np.array([reward], dtype=np.float32))
            collisions += int(bool(info.get("collided", False)))
            if terminated or truncated:
                end_reason = "terminated" if terminated else "truncated"
                done = True
                break
        recorded = np.stack(cols["action"])
        actions, repaired, dropped = repair_stop_labels(recorded)
        stops = np.linalg.norm(recorded, axis=1) < STOP_NORM
        actions = make_repairs_safe(actions, stops, states, u.occupancy.free, u.params.agent)
        keep = len(actions) - dropped
        if keep == 0:
            raise RuntimeError(
                f"episode {spec.index} ({spec.expert} on {spec.map_spec}): every label is a stop"
            )
        cols = {k: v[:keep] for k, v in cols.items()}
        cols["action"] = list(actions[:keep])
        frames = stack_frames(cols)
        colliding = colliding_labels(states[:keep], actions[:keep], u.occupancy.free, u.params.agent)
        ws = u.world_state
        provenance = {
            "source": "env",
            "map_id": u.occupancy.name,
            "env_kwargs": env_kwargs(self.config, spec.map_spec)
            | ({"reset_options": options} if options else {}),
            "env_params": dataclasses.asdict(u.params),
            "n_targets": int(ws.n_targets),
            "end_reason": end_reason,
            "env_done": done,
            "collisions": collisions,
            "expert_mode_counts": dict(getattr(expert, "mode_counts", {})),
            "perturbation": perturb.provenance() | {"start_xy_th": start},
            **({"dagger": driver.provenance()} if driver is not None else {}),
            "expert_fallbacks": dict(getattr(expert, "fallback_counts", {})),
            "expert_decisions": int(getattr(expert, "n_decisions", 0)),
            "stop_labels_repaired": repaired,
            "stop_frames_dropped": dropped,
            "colliding_labels": colliding,
        }
        return DatasetEpisode(spec=spec, frames=frames, provenance=provenance)
