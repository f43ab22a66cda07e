"""Policy diagnostics on the episodes of a built dataset (``lerobot-matt diagnose``).

Two checks, both binned by the agent's distance to the nearest wall (the chamfer distance of the map at
the agent's position; the footprint's half side is 2.5 px, the experts keep 8 px more):

* **open loop**: the policy sees the recorded observation windows of an episode and its first executed
  action is compared with the expert's label of that frame;
* **closed loop** (``replay``): the episode's env is rebuilt from its provenance (map, parameters, seed),
  the policy drives, and at every visited state the episode's expert is asked what it would do (the
  DAgger labeller); collisions, the distance to the recorded expert path and the action error against
  those labels are recorded.

A training episode replayed closed loop is the overfit check: a policy that fits its data must retrace
the expert without touching a wall. Held-out episodes give the generalisation gap.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

WALL_BINS_PX = (0.0, 4.0, 8.0, 12.0, 20.0, float("inf"))


@dataclass
class StepRows:
    """Per-step arrays of one check (concatenated over episodes)."""

    wall_dist: list[float] = field(default_factory=list)
    error: list[float] = field(default_factory=list)

    def add(self, wall: float, predicted: np.ndarray, label: np.ndarray) -> None:
        self.wall_dist.append(float(wall))
        self.error.append(float(np.linalg.norm(np.asarray(predicted) - np.asarray(label))))

    def binned(self) -> list[dict[str, Any]]:
        """One row per wall-distance bin: frames, mean and median L2 error (normalised action units)."""
        dist = np.asarray(self.wall_dist)
        err = np.asarray(self.error)
        rows = []
        for lo, hi in itertools.pairwise(WALL_BINS_PX):
            sel = (dist >= lo) & (dist < hi)
            rows.append(
                {
                    "bin_px": f"[{lo:g}, {hi:g})",
                    "frames": int(sel.sum()),
                    "mean_error": float(err[sel].mean()) if sel.any() else None,
                    "median_error": float(np.median(err[sel])) if sel.any() else None,
                }
            )
        rows.append(
            {
                "bin_px": "all",
                "frames": len(err),
                "mean_error": float(err.mean()) if len(err) else None,
                "median_error": float(np.median(err)) if len(err) else None,
            }
        )
        return rows


def episode_provenance(root: Path) -> list[dict[str, Any]]:
    """The per-episode provenance rows of a dataset built by ``lerobot-matt build-dataset``."""
    from lerobot_matt.dataset_builders.provenance import EPISODES_META, read_jsonl

    path = Path(root) / EPISODES_META
    if not path.is_file():
        raise FileNotFoundError(
            f"{path} not found: {root} is not a dataset built by lerobot-matt build-dataset"
        )
    return read_jsonl(path)


def episode_arrays(dataset: Any, episode: int) -> dict[str, np.ndarray]:
    """All frames of one episode as numpy arrays (T, ...), through LeRobot's reader."""
    start = int(dataset.meta.episodes["dataset_from_index"][episode])
    stop = int(dataset.meta.episodes["dataset_to_index"][episode])
    frames = [dataset[i] for i in range(start, stop)]
    return {key: np.stack([np.asarray(f[key]) for f in frames]) for key in frames[0] if key != "task"}


def replay_env(provenance: dict[str, Any]) -> tuple[gym.Env, dict[str, Any]]:
    """The env of a recorded episode and the ``reset`` arguments that reproduce its start state."""
    from lerobot_matt._registration import GYM_ID, register_gym

    register_gym()
    kwargs = dict(provenance["env_kwargs"])
    options = kwargs.pop("reset_options", None)
    env = gym.make(GYM_ID, **kwargs)
    return env, {"seed": int(provenance["episode_seed"]), "options": options}


def wall_distance(env: gym.Env, pose: np.ndarray) -> float:
    """Chamfer distance [px] of the map at the agent's (rounded) position."""
    occ: Any = env.unwrapped.occupancy  # type: ignore[attr-defined]
    x = int(np.clip(round(float(pose[0])), 0, occ.width - 1))
    y = int(np.clip(round(float(pose[1])), 0, occ.height - 1))
    return float(occ.dist[y, x])


@dataclass
class ReplayResult:
    """Closed-loop replay of one recorded episode."""

    episode: int
    steps: int
    blocked_steps: int
    first_blocked_step: int | None
    frozen: bool
    mean_path_gap_px: float
    explored_policy: float


def replay_episode(
    method: Any, provenance: dict[str, Any], expert_path: np.ndarray | None, rows: StepRows, max_steps: int
) -> ReplayResult:
    """Drive ``method`` (``reset(seed)`` / ``act(obs, env)``) on a recorded episode's env; the episode's
    expert labels every visited state. ``expert_path`` (T, 3) is the recorded expert trajectory."""
    from lerobot_matt.dataset_builders.experts import ExpertView, make_expert

    env, reset_args = replay_env(provenance)
    try:
        obs, info = env.reset(**reset_args)
        base: Any = env.unwrapped
        method.reset(reset_args["seed"])
        expert = make_expert(provenance["expert"])
        expert.reset(base.occupancy, base.params, np.random.default_rng(reset_args["seed"]))
        blocked = 0
        first_blocked = None
        gaps = []
        n = min(max_steps, int(provenance["length"]))
        t = 0
        for t in range(n):
            ws = base.world_state
            if expert_path is not None and t < len(expert_path):
                gaps.append(float(np.hypot(*(ws.pose[:2] - expert_path[t, :2]))))
            label = np.asarray(expert.act(ExpertView.from_world_state(ws)), dtype=np.float32)
            action = np.asarray(method.act(obs, env), dtype=np.float32)
            rows.add(wall_distance(env, ws.pose), action, label)
            obs, _, terminated, truncated, info = env.step(action)
            if info.get("collided", False):
                blocked += 1
                first_blocked = t if first_blocked is None else first_blocked
            if terminated or truncated:
                break
        return ReplayResult(
            episode=int(provenance["episode_index"]),
            steps=t + 1,
            blocked_steps=blocked,
            first_blocked_step=first_blocked,
            frozen=bool(base.world_state.frozen),
            mean_path_gap_px=float(np.mean(gaps)) if gaps else float("nan"),
            explored_policy=float(info["explored_fraction"]),
        )
    finally:
        env.close()


def open_loop(
    policy: Any,
    postprocessor: Any,
    dataset: Any,
    episodes: Sequence[int],
    rows: StepRows,
    samples: int = 1,
    best_rows: StepRows | None = None,
) -> None:
    """First executed action of the policy on each recorded window vs the expert's label.

    ``rows`` gets the first sample's error. With ``samples`` > 1 each window is sampled that many times in
    one batch and ``best_rows`` gets the error of the sample closest to the label: a small best-of-N error
    beside a large one-sample error means the label is one of the policy's modes, but it samples others.
    """
    import torch
    from einops import rearrange
    from lerobot.utils.constants import ACTION, OBS_STATE

    if samples < 1 or (samples > 1) != (best_rows is not None):
        raise ValueError(f"open_loop: samples={samples} needs best_rows exactly when samples > 1")
    cfg = policy.config
    n_obs = cfg.n_obs_steps
    provenance = episode_provenance(Path(dataset.root))
    for ep in episodes:
        arrays = episode_arrays(dataset, ep)
        env, _ = replay_env(provenance[ep])
        try:
            length = arrays[ACTION].shape[0]
            keys = [k for k in cfg.input_features]
            for start in range(0, length, 64):
                idx = np.arange(start, min(start + 64, length))
                # LeRobot pads the window before the episode start with the first frame.
                window = np.clip(idx[:, None] + np.arange(-n_obs + 1, 1)[None, :], 0, length - 1)
                # (N * B, T_o, ...): the N draws of a window are N rows of one batch, sample-major.
                batch = {
                    k: torch.from_numpy(arrays[k][window]).repeat(samples, *[1] * (arrays[k].ndim))
                    for k in keys
                }
                with torch.inference_mode():
                    chunk = policy.predict_action_chunk(batch)  # (N * B, T_a, 2) normalised
                    first = postprocessor(chunk[:, 0]).numpy()
                first = rearrange(first, "(n b) a -> n b a", n=samples)
                labels = arrays[ACTION][idx]  # (B, 2)
                best = np.linalg.norm(first - labels[None], axis=-1).argmin(axis=0)  # (B,)
                for j, t in enumerate(idx):
                    wall = wall_distance(env, arrays[OBS_STATE][t])
                    rows.add(wall, first[0, j], labels[j])
                    if best_rows is not None:
                        best_rows.add(wall, first[best[j], j], labels[j])
        finally:
            env.close()
