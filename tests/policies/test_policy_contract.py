"""What every MATT policy type promises, checked the same way for ``matt_diff`` and ``matt_bc``.

Defaults (the cpu preset), config + weights save/load, configs saved by earlier versions (the
``fixtures/<type>_config_v0`` files, written before the encoder fields moved to ``MattEncoderFields``,
the shipped model's config before ``config_version``, and the shipped checkpoint) and the presets, the
flat command-line flags, the action shapes, the processors' error on missing normalisation stats, and a
seeded regression artefact: the outputs of a tiny seeded policy on a seeded batch, stored in
``fixtures/regression_<type>.npz``. Regenerate it (only after a deliberate change of the numbers) with
``MATT_REGEN_FIXTURES=1 pytest tests/policies/test_policy_contract.py``.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, replace
from pathlib import Path

import draccus
import numpy as np
import pytest
import torch
from lerobot.configs import PreTrainedConfig
from lerobot.policies.factory import get_policy_class, make_pre_post_processors
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_matt.policies.matt_diff.config_migration import CONFIG_VERSION, V1_DEFAULTS, V1_REMOVED

from .conftest import POLICY_TYPES, make_frame_of, make_window_of, tiny_config

FIXTURES = Path(__file__).resolve().parent / "fixtures"
REPO = Path(__file__).resolve().parents[2]
# config.json files written by earlier versions of the package.
SAVED_BEFORE = [
    ("matt_diff", FIXTURES / "matt_diff_config_v0"),
    ("matt_bc", FIXTURES / "matt_bc_config_v0"),
    ("matt_diff", REPO / "tests" / "fixtures" / "shipped_config_v1"),
    ("matt_diff", REPO / "pretrained" / "matt_diff_cpu"),
]
PRESETS = sorted((REPO / "policies").glob("*/presets/*.json"))
# The documented cpu-preset horizons (n_obs_steps, horizon, n_action_steps).
CPU_HORIZONS = {"matt_diff": (2, 16, 4), "matt_bc": (2, 8, 4)}


def build(policy_type: str, seed: int = 0, **overrides: object) -> torch.nn.Module:
    cfg = tiny_config(policy_type, **overrides)
    torch.manual_seed(seed)
    return get_policy_class(policy_type)(cfg).eval()


def regression_outputs(policy_type: str) -> dict[str, np.ndarray]:
    """Seeded weights, batch and sampling noise -> chunk, first action and training loss."""
    policy = build(policy_type, seed=0)
    window = make_window_of(policy.config, batch=2, seed=1)
    torch.manual_seed(2)
    chunk = policy.predict_action_chunk(window)
    torch.manual_seed(3)
    action = policy.select_action(make_frame_of(batch=2, seed=4))
    torch.manual_seed(5)
    loss = policy.train().forward(window)[0]
    return {
        "chunk": chunk.detach().numpy(),
        "action": action.detach().numpy(),
        "loss": loss.detach().numpy()[None],
    }


@pytest.mark.parametrize("policy_type", POLICY_TYPES)
def test_defaults_are_the_cpu_preset(policy_type: str) -> None:
    cfg = PreTrainedConfig.get_choice_class(policy_type)()
    assert cfg.type == policy_type
    assert (cfg.n_obs_steps, cfg.horizon, cfg.n_action_steps) == CPU_HORIZONS[policy_type]
    assert cfg.push_to_hub is False
    assert OBS_STATE in cfg.unnormalized_keys


@pytest.mark.parametrize("policy_type", POLICY_TYPES)
def test_save_load_round_trip_of_config_and_weights(policy_type: str, tmp_path: Path) -> None:
    policy = build(policy_type, seed=7)
    policy.save_pretrained(tmp_path / "ckpt")
    loaded = get_policy_class(policy_type).from_pretrained(tmp_path / "ckpt")
    assert loaded.config == policy.config
    assert not loaded.training
    state, reloaded = policy.state_dict(), loaded.state_dict()
    assert state.keys() == reloaded.keys()
    for key, value in state.items():
        assert torch.equal(value, reloaded[key]), key


@pytest.mark.parametrize("policy_type", POLICY_TYPES)
def test_action_shapes(policy_type: str) -> None:
    policy = build(policy_type)
    cfg = policy.config
    assert policy.select_action(make_frame_of(batch=3)).shape == (3, 2)
    chunk = policy.predict_action_chunk(make_window_of(cfg, batch=3))
    assert chunk.shape == (3, cfg.n_action_steps, 2) and torch.isfinite(chunk).all()


@pytest.mark.parametrize("policy_type", POLICY_TYPES)
def test_seeded_outputs_match_the_stored_artefact(policy_type: str) -> None:
    path = FIXTURES / f"regression_{policy_type}.npz"
    got = regression_outputs(policy_type)
    if os.environ.get("MATT_REGEN_FIXTURES") == "1":
        FIXTURES.mkdir(exist_ok=True)
        np.savez(path, **got)
    stored = np.load(path)
    assert set(stored.files) == set(got)
    for key, value in got.items():
        np.testing.assert_allclose(value, stored[key], rtol=1e-5, atol=1e-5, err_msg=key)


@pytest.mark.parametrize("policy_type", POLICY_TYPES)
def test_missing_normalisation_stats_are_named(policy_type: str) -> None:
    # observation.state normalised (not in unnormalized_keys) but the stats lack it.
    cfg = tiny_config(policy_type, unnormalized_keys=())
    stats = {ACTION: {"min": torch.full((2,), -1.0), "max": torch.ones(2)}}
    with pytest.raises(ValueError, match=rf"'{OBS_STATE}'.*\['min', 'max'\]"):
        make_pre_post_processors(cfg, dataset_stats=stats)


# Fields added after the version-1 fixtures were saved, with the values an old config loads with (the
# version-1 defaults), and the fields removed in version 2 (config_migration.py).
ADDED_SINCE_SAVED: dict[str, dict[str, object]] = {
    "matt_diff": {
        "clearance_input": False,
        "clearance_sectors": 16,
        "clearance_range_cells": 20,
        "sample_temperature": 1.0,
        "safe_sample_temperature": 1.0,  # = sample_temperature
        "optimizer_fused": True,
        "safe_identify_momentum": False,
    },
    "matt_bc": {},
}


@pytest.mark.parametrize(("policy_type", "saved"), SAVED_BEFORE, ids=lambda v: getattr(v, "name", v))
def test_configs_saved_before_load_and_save_the_same_json(
    policy_type: str, saved: Path, tmp_path: Path
) -> None:
    cfg = PreTrainedConfig.from_pretrained(saved)
    assert type(cfg) is PreTrainedConfig.get_choice_class(policy_type)
    old = json.loads((saved / "config.json").read_text())
    if saved.parent == FIXTURES:  # saved from the defaults of their day: the version-1 defaults now
        v1 = {k: v for k, v in ADDED_SINCE_SAVED[policy_type].items() if k in V1_DEFAULTS[policy_type]}
        assert cfg == replace(type(cfg)(), **v1)
    cfg._save_pretrained(tmp_path)
    new = json.loads((tmp_path / "config.json").read_text())
    if "config_version" in old:  # saved at the current version: it round-trips unchanged
        assert new == old
        return
    kept = {k: v for k, v in old.items() if k not in V1_REMOVED[policy_type]}
    added = {k: v for k, v in ADDED_SINCE_SAVED[policy_type].items() if k not in old}
    assert new == {**kept, **added, "config_version": CONFIG_VERSION}


@pytest.mark.parametrize("preset", PRESETS, ids=lambda p: f"{p.parent.parent.name}-{p.stem}")
def test_presets_load_with_every_value(preset: Path, tmp_path: Path) -> None:
    policy = json.loads(preset.read_text())["policy"]
    (tmp_path / "config.json").write_text(json.dumps(policy))
    cfg = PreTrainedConfig.from_pretrained(tmp_path)
    assert cfg.type == policy.pop("type") == preset.parent.parent.name
    for key, value in policy.items():
        if key == "device":  # falls back to the cpu on a machine without the preset's device
            continue
        got = getattr(cfg, key)
        assert (list(got) if isinstance(got, tuple) else got) == value, key


@dataclass
class _Cli:
    policy: PreTrainedConfig | None = None


@pytest.mark.parametrize("policy_type", POLICY_TYPES)
def test_encoder_fields_are_flat_cli_flags(policy_type: str) -> None:
    args = [f"--policy.type={policy_type}", "--policy.map_n_layers=4", "--policy.target_embed_dim=32"]
    cfg = draccus.parse(config_class=_Cli, args=args).policy
    assert type(cfg) is PreTrainedConfig.get_choice_class(policy_type)
    assert (cfg.map_n_layers, cfg.target_embed_dim) == (4, 32)
    assert cfg.frame_encoder_config().map_encoder.performer.n_layers == 4
