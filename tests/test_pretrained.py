"""The shipped model (``pretrained/matt_diff_cpu``): it loads, its open-loop outputs are pinned, and its
closed loop keeps the properties that hold on any CPU.

Open loop: fixed observations (real env frames, stored in ``fixtures/shipped_open_loop.npz``) and fixed
noise give the same action chunks and the same safe-sampling choice on every x86 CPU and ATen kernel set
up to float32 rounding. Regenerate the fixture (only after a deliberate change of the model) with
``MATT_REGEN_FIXTURES=1 pytest tests/test_pretrained.py``.

Closed loop: a closed loop amplifies rounding, so per-episode figures differ between CPUs. The test asks
for no collision and no freeze in any episode, and for the aggregate figures inside the band that
``figures.json`` derives from runs under every kernel set and several sampling seeds
(``lerobot_matt.pretrained``). CI runs this module under two kernel sets (``make test``).
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from lerobot.utils.constants import ACTION

from lerobot_matt.pretrained import (
    BAND_KEYS,
    FIGURES_MAP,
    FIGURES_PROTOCOL,
    FIGURES_SEEDS,
    FIGURES_STEPS,
    SHIPPED_MATT_DIFF,
    aggregates,
    band_from_runs,
    figure_episodes,
    shipped_matt_diff,
)

FIGURES = SHIPPED_MATT_DIFF / "figures.json"
OPEN_LOOP = Path(__file__).resolve().parent / "fixtures" / "shipped_open_loop.npz"
# Two states of the figures' map (episode seed, steps driven straight ahead before the window).
OPEN_LOOP_STATES = ((0, 3), (1, 12))
# float32 rounding of another kernel set moves the chunks by about 1e-6 (measured: default vs avx2);
# a changed model moves them by far more than this.
OPEN_LOOP_ATOL = 1e-4


def test_shipped_model_is_small_and_complete() -> None:
    root = shipped_matt_diff()
    names = {p.name for p in root.iterdir()}
    needed = {"config.json", "model.safetensors", "policy_preprocessor.json", "policy_postprocessor.json"}
    assert needed <= names
    assert sum(p.stat().st_size for p in root.iterdir()) <= 20 * 2**20
    config = json.loads((root / "config.json").read_text())
    assert config["type"] == "matt_diff" and config["safe_sampling"] is True
    # Safe sampling's dynamics come from the training data's provenance (the reference preset).
    assert (config["safe_momentum"], config["safe_max_step_px"]) == (0.5, 10.0)


def _env_frames() -> dict[str, np.ndarray]:
    """Raw observations (state, T_o = 2 frames, ...) of ``OPEN_LOOP_STATES``: what the env hands a policy."""
    from lerobot_matt.evaluation.env_factory import make_eval_env

    env = make_eval_env(FIGURES_MAP, FIGURES_PROTOCOL, FIGURES_STEPS)
    frames: dict[str, list[np.ndarray]] = {}
    for seed, steps in OPEN_LOOP_STATES:
        obs, _ = env.reset(seed=seed)
        window = [obs]
        for _ in range(steps):
            obs, *_ = env.step(np.array([0.0, 1.0], np.float32))
            window = [window[-1], obs]
        for key in obs:
            frames.setdefault(key, []).append(np.stack([f[key] for f in window]))
    env.close()
    return {key: np.stack(v) for key, v in frames.items()}


def _open_loop_outputs(frames: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The shipped model on stored frames with fixed noise: plain chunks and the safe-sampling chunk."""
    from lerobot.envs.utils import preprocess_observation

    from lerobot_matt.evaluation.learned import LeRobotPolicyMethod

    method = LeRobotPolicyMethod("matt_diff_safe", shipped_matt_diff(), "cpu")
    policy, cfg = method.policy, method.policy.config
    n_states, n_obs = frames["agent_pos"].shape[:2]
    batches = [
        method.preprocessor(
            {**preprocess_observation({k: v[:, t] for k, v in frames.items()}), "task": [""] * n_states}
        )
        for t in range(n_obs)
    ]
    generator = torch.Generator().manual_seed(0)
    shape = (n_states * cfg.safe_n_candidates, cfg.horizon, cfg.action_feature.shape[0])
    noise = torch.randn(shape, generator=generator)
    window = {
        k: torch.stack([b[k] for b in batches], dim=1) for k, v in batches[0].items() if torch.is_tensor(v)
    }
    with torch.inference_mode():
        plain = policy.predict_action_chunk(window, noise=noise[:n_states])
        policy.reset()
        for batch in batches:
            # Empty the action queue so that the chunk is drawn from the whole window, not frame 0 alone.
            policy._queues[ACTION].clear()
            first = policy.select_action(batch, noise=noise)
        safe = torch.cat([first[:, None], torch.stack(list(policy._queues[ACTION]), dim=1)], dim=1)
    return {"plain_chunk": plain.numpy(), "safe_chunk": safe.numpy()}


def test_shipped_model_open_loop_outputs_are_pinned() -> None:
    if os.environ.get("MATT_REGEN_FIXTURES") == "1":
        frames = _env_frames()
        np.savez_compressed(
            OPEN_LOOP, **{f"obs.{k}": v for k, v in frames.items()}, **_open_loop_outputs(frames)
        )
    stored = np.load(OPEN_LOOP, allow_pickle=False)
    frames = {k.removeprefix("obs."): stored[k] for k in stored.files if k.startswith("obs.")}
    got = _open_loop_outputs(frames)
    assert set(got) == {k for k in stored.files if not k.startswith("obs.")}
    for key, value in got.items():
        np.testing.assert_allclose(value, stored[key], rtol=0, atol=OPEN_LOOP_ATOL, err_msg=key)


def test_band_rule() -> None:
    runs = [
        {"targets_ever_detected": t, "explored_fraction": e} for t, e in ((4, 0.40), (6, 0.50), (5, 0.45))
    ]
    band = band_from_runs(runs)
    assert band["targets_ever_detected"] == pytest.approx([1.0, 9.0])  # 5 ± 4 * 1
    assert band["explored_fraction"] == pytest.approx([0.25, 0.65])  # 0.45 ± 4 * 0.05
    same = band_from_runs([{"targets_ever_detected": 3, "explored_fraction": 0.3}] * 2)
    assert same["targets_ever_detected"] == [2.0, 4.0]  # the minimum half width
    with pytest.raises(ValueError, match="at least 2 runs"):
        band_from_runs(runs[:1])


@pytest.mark.slow
@pytest.mark.closed_loop
def test_shipped_model_closed_loop_stays_in_its_band(tmp_path: Path) -> None:
    figures: dict[str, Any] = json.loads(FIGURES.read_text())
    assert (figures["map"], tuple(figures["seeds"]), figures["protocol"], figures["max_steps"]) == (
        FIGURES_MAP,
        FIGURES_SEEDS,
        FIGURES_PROTOCOL,
        FIGURES_STEPS,
    )
    model = tmp_path / "model"
    shutil.copytree(shipped_matt_diff(), model)
    episodes = figure_episodes(model, tmp_path / "eval")
    assert [e["seed"] for e in episodes] == list(FIGURES_SEEDS)
    for episode in episodes:
        assert episode["collision_freeze"] == 0.0 and episode["collision_terminated"] == 0.0, episode
    got = aggregates(episodes)
    for key in BAND_KEYS:
        lo, hi = figures["band"][key]
        assert lo <= got[key] <= hi, (key, got[key], figures["band"], os.environ.get("ATEN_CPU_CAPABILITY"))
