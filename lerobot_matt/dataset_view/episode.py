"""One episode of a built dataset, with the world it was recorded in.

The frames come through LeRobot's reader. The world comes from the episode's provenance
(``meta/matt_episodes.jsonl``): the env is reset with the recorded seed and options, which gives the
occupancy map and the true targets at step 0. The targets' Brownian motion draws from their own
generators and never depends on the agent (``envs/world/simulation.py``: ``step_targets`` only reads the
target noise and the map), so stepping the targets alone reproduces their true positions at every
frame without replaying the agent. Synthetic datasets have no env: their episodes have no world.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from lerobot.utils.constants import ACTION, OBS_STATE, REWARD

from lerobot_matt.dataset_builders.features import FPS, OBS_EGO_MAP, OBS_TARGET_MASK, OBS_TARGETS


@dataclass
class EpisodeView:
    """Arrays of one episode (T frames, K slots, N true targets)."""

    episode: int
    task: str
    state: np.ndarray  # (T, 3) x, y, theta
    targets: np.ndarray  # (T, K, 5) belief mean and covariance per slot
    mask: np.ndarray  # (T, K) 1 = slot in the detected set
    ego_codes: np.ndarray  # (T, 4, 128, 128) uint8
    action: np.ndarray  # (T, 2)
    reward: np.ndarray  # (T,)
    free: np.ndarray | None  # (H, W) bool occupancy (True = free), None without an env
    true_targets: np.ndarray | None  # (T, N, 2), None without an env
    fps: int = FPS

    @property
    def length(self) -> int:
        return len(self.state)


def true_target_tracks(provenance: dict[str, Any], length: int) -> tuple[np.ndarray, np.ndarray]:
    """(occupancy free mask (H, W), true target positions (length, N, 2)) of a recorded env episode."""
    from lerobot_matt.envs.world.targets import step_targets
    from lerobot_matt.evaluation.diagnostics import replay_env

    env, reset_args = replay_env(provenance)
    try:
        env.reset(**reset_args)
        base: Any = env.unwrapped
        free = np.asarray(base.occupancy.free, dtype=bool)
        state = base.world_state
        pos = np.asarray(state.target_pos, dtype=np.float64)[: state.n_targets]
        tracks = [pos]
        for _ in range(length - 1):
            pos = step_targets(pos, state.target_noise, free) if len(pos) else pos
            tracks.append(pos)
        return free, np.stack(tracks)
    finally:
        env.close()


def load_episode(root: Path, episode: int, repo_id: str = "local/dataset") -> EpisodeView:
    """Episode ``episode`` of the dataset in ``root`` (frames by LeRobot, world from the provenance)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_matt.dataset_builders.provenance import EPISODES_META, read_jsonl
    from lerobot_matt.evaluation.diagnostics import episode_arrays

    dataset = LeRobotDataset(repo_id, root=root, video_backend="pyav")
    n = dataset.meta.total_episodes
    if not 0 <= episode < n:
        raise IndexError(f"episode_index {episode} out of range: {root} has {n} episodes")
    arrays = episode_arrays(dataset, episode)
    for key in (OBS_STATE, OBS_TARGETS, OBS_TARGET_MASK, OBS_EGO_MAP, ACTION):
        if key not in arrays:
            raise KeyError(f"{root}: feature {key!r} missing (not a lerobot-matt dataset?)")
    rows = {int(r["episode_index"]): r for r in read_jsonl(Path(root) / EPISODES_META)}
    row = rows.get(episode, {})
    free = tracks = None
    if row.get("source") == "env":
        free, tracks = true_target_tracks(row, len(arrays[OBS_STATE]))
    return EpisodeView(
        episode=episode,
        task=str(dataset.meta.episodes[episode]["tasks"][0]),
        state=arrays[OBS_STATE].astype(np.float64),
        targets=arrays[OBS_TARGETS].astype(np.float64),
        mask=arrays[OBS_TARGET_MASK] > 0.5,
        ego_codes=arrays[OBS_EGO_MAP].astype(np.uint8),
        action=arrays[ACTION].astype(np.float64),
        reward=arrays[REWARD].reshape(-1).astype(np.float64)
        if REWARD in arrays
        else np.zeros(len(arrays[OBS_STATE])),
        free=free,
        true_targets=tracks,
        fps=int(dataset.meta.fps),
    )
