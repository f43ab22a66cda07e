"""``load_dqn_policy`` reads model.zip without unpickling: same Q-values as SB3's own load, and a zip with
a malicious serialized entry loads without running it."""

from __future__ import annotations

import base64
import json
import os
import pickle
import shutil
import zipfile
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import DQN
from stable_baselines3.common.save_util import load_from_zip_file

from lerobot_matt.baselines.discrete_actions import ACTION_TABLE
from lerobot_matt.baselines.dqn_checkpoint import META_FILE, MODEL_FILE, load_dqn_policy
from lerobot_matt.baselines.dqn_observation import dqn_observation


class _MakeDir:
    """Unpickling this creates ``path``: the stand-in for arbitrary code in a crafted file."""

    def __init__(self, path: Path) -> None:
        self.path = str(path)

    def __reduce__(self) -> tuple[object, tuple[str, int, bool]]:
        return os.makedirs, (self.path, 0o777, True)  # exist_ok: the file holds it in several entries


def _observations(make_env: Callable[..., gym.Env], n: int = 20) -> list[dict[str, np.ndarray]]:
    env = make_env("procedural:5")
    obs, _ = env.reset(seed=4)
    out = [obs]
    rng = np.random.default_rng(3)
    for _ in range(n - 1):
        obs, _, term, trunc, _ = env.step(ACTION_TABLE[int(rng.integers(16))] / 10.0)
        out.append(obs)
        if term or trunc:
            obs, _ = env.reset()
    return out


def _rewrite_zip(src: Path, dst: Path, replace: dict[str, bytes]) -> None:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for name in zin.namelist():
            zout.writestr(name, replace.get(name, zin.read(name)))


def _copy_checkpoint(trained: Path, dst: Path) -> Path:
    dst.mkdir()
    shutil.copy(trained / META_FILE, dst / META_FILE)
    return dst


def _malicious_data(trained: Path, marker: Path) -> bytes:
    """The zip's ``data`` JSON with every serialized entry replaced by a pickle that creates ``marker``."""
    with zipfile.ZipFile(trained / MODEL_FILE) as zin:
        data = json.loads(zin.read("data"))
    payload = base64.b64encode(pickle.dumps(_MakeDir(marker))).decode()
    serialized = [k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v]
    assert "policy_class" in serialized and "observation_space" in serialized
    for key in serialized:
        data[key][":serialized:"] = payload
    return json.dumps(data).encode()


def test_same_q_values_and_actions_as_sb3_load(
    trained_checkpoint: Path, make_env: Callable[..., gym.Env]
) -> None:
    ours = load_dqn_policy(trained_checkpoint).model
    sb3 = DQN.load(str(trained_checkpoint / MODEL_FILE), device="cpu", custom_objects={"buffer_size": 1})
    assert ours.state_dict().keys() == sb3.policy.state_dict().keys()
    for obs in _observations(make_env):
        dqn_obs = dqn_observation(obs, 2)
        with torch.no_grad():
            q_ours = ours.q_net(ours.obs_to_tensor(dqn_obs)[0])
            q_sb3 = sb3.q_net(sb3.policy.obs_to_tensor(dqn_obs)[0])
        assert torch.equal(q_ours, q_sb3)
        assert ours.predict(dqn_obs, deterministic=True)[0] == sb3.predict(dqn_obs, deterministic=True)[0]


def test_malicious_serialized_entry_is_not_executed(
    trained_checkpoint: Path, make_env: Callable[..., gym.Env], tmp_path: Path
) -> None:
    # The payload is live: SB3's own loader runs it.
    sb3_marker = tmp_path / "ran_in_sb3"
    crafted = _copy_checkpoint(trained_checkpoint, tmp_path / "crafted_sb3")
    _rewrite_zip(
        trained_checkpoint / MODEL_FILE,
        crafted / MODEL_FILE,
        {"data": _malicious_data(trained_checkpoint, sb3_marker)},
    )
    load_from_zip_file(crafted / MODEL_FILE, device="cpu")
    assert sb3_marker.exists()

    marker = tmp_path / "ran_in_ours"
    crafted = _copy_checkpoint(trained_checkpoint, tmp_path / "crafted")
    _rewrite_zip(
        trained_checkpoint / MODEL_FILE,
        crafted / MODEL_FILE,
        {"data": _malicious_data(trained_checkpoint, marker)},
    )
    policy = load_dqn_policy(crafted)
    clean = load_dqn_policy(trained_checkpoint)
    for obs in _observations(make_env, n=5):
        np.testing.assert_array_equal(policy.act(obs), clean.act(obs))
    assert not marker.exists()


def test_pickled_object_in_the_weights_is_refused(trained_checkpoint: Path, tmp_path: Path) -> None:
    marker = tmp_path / "ran"
    crafted = _copy_checkpoint(trained_checkpoint, tmp_path / "crafted")
    weights = tmp_path / "policy.pth"
    torch.save({"q_net.q_net.0.weight": _MakeDir(marker)}, weights)
    _rewrite_zip(trained_checkpoint / MODEL_FILE, crafted / MODEL_FILE, {"policy.pth": weights.read_bytes()})
    with pytest.raises(ValueError, match=r"policy.pth is not a plain tensor state dict"):
        load_dqn_policy(crafted)
    assert not marker.exists()


def test_bad_model_zips_name_the_file(trained_checkpoint: Path, tmp_path: Path) -> None:
    not_zip = _copy_checkpoint(trained_checkpoint, tmp_path / "not_zip")
    (not_zip / MODEL_FILE).write_bytes(b"not a zip")
    with pytest.raises(ValueError, match=rf"{not_zip / MODEL_FILE} is not a readable zip"):
        load_dqn_policy(not_zip)

    truncated = _copy_checkpoint(trained_checkpoint, tmp_path / "truncated")
    blob = (trained_checkpoint / MODEL_FILE).read_bytes()
    (truncated / MODEL_FILE).write_bytes(blob[: len(blob) // 2])
    with pytest.raises(ValueError, match=r"is not a readable zip"):
        load_dqn_policy(truncated)

    no_weights = _copy_checkpoint(trained_checkpoint, tmp_path / "no_weights")
    with (
        zipfile.ZipFile(trained_checkpoint / MODEL_FILE) as zin,
        zipfile.ZipFile(no_weights / MODEL_FILE, "w") as zout,
    ):
        zout.writestr("data", zin.read("data"))
    with pytest.raises(ValueError, match=r"lacks \['policy.pth'\]"):
        load_dqn_policy(no_weights)

    meta = json.loads((trained_checkpoint / META_FILE).read_text())
    other_run = _copy_checkpoint(trained_checkpoint, tmp_path / "other_run")
    shutil.copy(trained_checkpoint / MODEL_FILE, other_run / MODEL_FILE)
    (other_run / META_FILE).write_text(json.dumps({**meta, "config": {**meta["config"], "seed": 99}}))
    with pytest.raises(ValueError, match=r"not written with this checkpoint's dqn_checkpoint.json: seed=7"):
        load_dqn_policy(other_run)

    other_net = _copy_checkpoint(trained_checkpoint, tmp_path / "other_net")
    shutil.copy(trained_checkpoint / MODEL_FILE, other_net / MODEL_FILE)
    (other_net / META_FILE).write_text(json.dumps({**meta, "config": {**meta["config"], "net_arch": [8]}}))
    with pytest.raises(ValueError, match=r"does not fit the network"):
        load_dqn_policy(other_net)
