"""Train the DQN baseline with stable-baselines3 and write a checkpoint (see ``dqn_checkpoint``)."""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import DQN
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv
from tqdm import tqdm

from lerobot_matt.baselines.dqn_checkpoint import MODEL_FILE, write_metadata
from lerobot_matt.baselines.dqn_config import DqnConfig
from lerobot_matt.baselines.dqn_env import make_dqn_env
from lerobot_matt.baselines.dqn_network import policy_kwargs
from lerobot_matt.envs.presets import make_params


@dataclass(frozen=True)
class DqnTrainResult:
    """Where the checkpoint went and how fast training ran (env steps over all envs)."""

    checkpoint_dir: Path
    timesteps: int
    wall_s: float
    env_steps_per_s: float
    episodes: int
    mean_episode_reward: float | None


class _ProgressCallback(BaseCallback):
    """tqdm bar over env steps with steps/s, epsilon and the recent mean episode reward."""

    model: DQN

    def __init__(self, total: int, enabled: bool) -> None:
        super().__init__()
        self.total = total
        self.enabled = enabled
        self.bar: tqdm[Any] | None = None
        self.episodes = 0

    def _on_training_start(self) -> None:
        self.bar = tqdm(total=self.total, unit="step", desc="train-dqn", disable=not self.enabled)

    def _on_step(self) -> bool:
        assert self.bar is not None
        self.bar.update(self.training_env.num_envs)
        dones = self.locals.get("dones")
        if dones is not None:
            self.episodes += int(np.sum(dones))
        if self.n_calls % 50 == 0:
            buffer = self.model.ep_info_buffer
            reward = float(np.mean([e["r"] for e in buffer])) if buffer else float("nan")
            self.bar.set_postfix(
                eps=f"{self.model.exploration_rate:.2f}", ep_rew=f"{reward:.1f}", ep=self.episodes
            )
        return True

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _raise_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def _in_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def build_model(config: DqnConfig) -> DQN:
    """The SB3 DQN over one env per map (``DummyVecEnv``), seeded with ``config.seed``."""

    def env_fn(spec: str) -> Callable[[], gym.Env]:
        return lambda: Monitor(make_dqn_env(config, spec))

    vec_env = DummyVecEnv([env_fn(spec) for spec in config.maps])
    return DQN(
        "MultiInputPolicy",
        vec_env,
        learning_rate=config.learning_rate,
        buffer_size=config.buffer_size,
        learning_starts=config.learning_starts,
        batch_size=config.batch_size,
        gamma=config.gamma,
        train_freq=config.train_freq,
        gradient_steps=config.gradient_steps,
        target_update_interval=config.target_update_interval,
        exploration_fraction=config.exploration_fraction,
        exploration_initial_eps=config.exploration_initial_eps,
        exploration_final_eps=config.exploration_final_eps,
        max_grad_norm=config.max_grad_norm,
        policy_kwargs=policy_kwargs(config),
        seed=config.seed,
        device="cpu",
        verbose=0,
    )


def train_dqn(config: DqnConfig, out_dir: str | Path, progress: bool = True) -> DqnTrainResult:
    """Train for ``config.timesteps`` env steps and save ``out_dir/{model.zip, dqn_checkpoint.json}``.

    ``out_dir`` must not hold a checkpoint already. On Ctrl-C or SIGTERM (e.g. ``timeout``) the partial
    model is saved (and says so in its metadata) before a ``KeyboardInterrupt`` propagates.
    """
    out = Path(out_dir)
    if (out / MODEL_FILE).exists():
        raise FileExistsError(f"{out / MODEL_FILE} exists; choose a new --out directory")
    out.mkdir(parents=True, exist_ok=True)
    model = build_model(config)
    callback = _ProgressCallback(config.timesteps, progress)
    start = time.perf_counter()
    interrupted = False
    previous = signal.signal(signal.SIGTERM, _raise_interrupt) if _in_main_thread() else None
    try:
        model.learn(total_timesteps=config.timesteps, callback=callback, progress_bar=False)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    wall = time.perf_counter() - start
    done = int(model.num_timesteps)
    buffer = model.ep_info_buffer
    mean_reward = float(np.mean([e["r"] for e in buffer])) if buffer else None
    model.save(str(out / MODEL_FILE))
    training = {
        "timesteps_done": done,
        "interrupted": interrupted,
        "wall_s": wall,
        "env_steps_per_s": done / wall if wall > 0 else 0.0,
        "episodes": callback.episodes,
        "mean_episode_reward_last_100": mean_reward,
        "torch_threads": torch.get_num_threads(),
    }
    write_metadata(out, config, make_params(config.env_preset).agent.max_step, training)
    if interrupted:
        raise KeyboardInterrupt
    return DqnTrainResult(out, done, wall, done / wall if wall > 0 else 0.0, callback.episodes, mean_reward)
