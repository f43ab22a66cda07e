"""Configs saved by earlier versions load through ``config_migration.migrate``, every branch of it, through
both of LeRobot's loaders: ``PreTrainedConfig.from_pretrained`` (``config.json``: ``--policy.path`` of
lerobot-train and lerobot-eval, ``<Policy>.from_pretrained``) and ``TrainPipelineConfig``
(``train_config.json``: ``--config_path``, ``--resume``); presets and ``--policy.type`` flags get the
current version. The real version-1 configs: ``tests/fixtures/shipped_config_v1`` (the shipped model's
``config.json`` and ``train_config.json`` before ``config_version``) and ``candidate_config_v1`` (a
20 000-step candidate that was never shipped)."""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import draccus
import pytest
from draccus.utils import DecodingError
from lerobot.configs import parser
from lerobot.configs.eval import EvalPipelineConfig
from lerobot.configs.policies import PreTrainedConfig
from lerobot.configs.train import TrainPipelineConfig

from lerobot_matt.compat import saved_config_migration
from lerobot_matt.policies.matt_bc.configuration_matt_bc import MattBcConfig
from lerobot_matt.policies.matt_diff.config_migration import (
    CONFIG_VERSION,
    V1_DEFAULTS,
    ConfigVersionError,
    migrate,
)
from lerobot_matt.policies.matt_diff.configuration_matt_diff import MattDiffConfig
from lerobot_matt.policies.matt_diff.presets import preset_path

REPO = Path(__file__).resolve().parents[3]
SHIPPED_V1 = REPO / "tests" / "fixtures" / "shipped_config_v1"
CANDIDATE_V1 = REPO / "tests" / "fixtures" / "candidate_config_v1"
SHIPPED = REPO / "pretrained" / "matt_diff_cpu"


def saved(directory: Path, **changes: Any) -> Path:
    """A copy of the shipped version-1 ``config.json`` in ``directory`` with ``changes`` (None: drop)."""
    config = json.loads((SHIPPED_V1 / "config.json").read_text())
    for key, value in changes.items():
        if value is None:
            config.pop(key, None)
        else:
            config[key] = value
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "config.json").write_text(json.dumps(config))
    return directory


def test_the_old_shipped_config_loads_as_the_resaved_one() -> None:
    old = PreTrainedConfig.from_pretrained(SHIPPED_V1)
    assert old == PreTrainedConfig.from_pretrained(SHIPPED)
    # The values it was sampled with, not the version-1 defaults.
    assert (old.clearance_input, old.sample_temperature, old.safe_sample_temperature) == (True, 0.15, 1.0)
    assert old.safe_identify_momentum and old.config_version == CONFIG_VERSION
    resaved = json.loads((SHIPPED / "config.json").read_text())
    assert resaved["config_version"] == CONFIG_VERSION and "safe_tie_break" not in resaved
    # In full, as save_pretrained writes it.
    assert set(resaved) == set(draccus.encode(old, PreTrainedConfig))


def test_the_candidate_config_drops_its_fast_kernels_switch() -> None:
    assert json.loads((CANDIDATE_V1 / "config.json").read_text())["fast_kernels"] is True
    cfg = PreTrainedConfig.from_pretrained(CANDIDATE_V1)
    assert type(cfg) is MattDiffConfig and not hasattr(cfg, "fast_kernels")
    assert cfg.optimizer_fused and (cfg.sample_temperature, cfg.safe_sample_temperature) == (0.15, 1.0)


def test_missing_fields_get_the_version_1_defaults(tmp_path: Path) -> None:
    cfg = PreTrainedConfig.from_pretrained(saved(tmp_path / "a", **dict.fromkeys(V1_DEFAULTS["matt_diff"])))
    assert (cfg.clearance_input, cfg.sample_temperature, cfg.safe_identify_momentum) == (False, 1.0, False)
    assert cfg.safe_sample_temperature == 1.0  # version 1's None: the plain temperature
    # None (saved, or absent) resolves to the config's own sample_temperature.
    absent = PreTrainedConfig.from_pretrained(saved(tmp_path / "b", safe_sample_temperature=None))
    assert absent.safe_sample_temperature == absent.sample_temperature == 0.15
    config = json.loads((saved(tmp_path / "c") / "config.json").read_text())
    assert (
        migrate("matt_diff", {**config, "safe_sample_temperature": None})["safe_sample_temperature"] == 0.15
    )


@pytest.mark.parametrize(
    "removed",
    [
        {"fast_kernels": False},
        {"fast_kernels": True},
        {"safe_robust_momentum": False},
        {"safe_tie_break": "motion"},
        {"expert_conditioning": False, "expert_names": ["frontier exploration"], "inference_expert": "front"},
        {"expert_dropout": 0.5, "expert_embed_dim": 8},
    ],
    ids=lambda r: ",".join(f"{k}={v}" for k, v in r.items()),
)
def test_removed_fields_that_hold_the_remaining_behaviour_are_dropped(
    removed: dict[str, Any], tmp_path: Path
) -> None:
    cfg = PreTrainedConfig.from_pretrained(saved(tmp_path, **removed))
    assert cfg == PreTrainedConfig.from_pretrained(SHIPPED_V1)
    assert not any(hasattr(cfg, name) for name in removed)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("expert_conditioning", True),
        ("safe_tie_break", "draw"),
        ("safe_tie_break", "explore"),
        ("safe_robust_momentum", True),
    ],
)
def test_removed_behaviours_are_refused_naming_the_field_and_value(
    field: str, value: object, tmp_path: Path
) -> None:
    with pytest.raises(ConfigVersionError, match=rf"removed in version 2: {field}={value!r}"):
        PreTrainedConfig.from_pretrained(saved(tmp_path, **{field: value}))


@pytest.mark.parametrize(
    ("version", "message"),
    [
        (3, "config_version=3 is newer than this lerobot_policy_matt_diff knows"),
        (0, "config_version must be an int >= 1, got 0"),
        ("2", "config_version must be an int >= 1, got '2'"),
        (True, "config_version must be an int >= 1, got True"),
    ],
)
def test_versions_this_code_does_not_know_are_errors(version: object, message: str, tmp_path: Path) -> None:
    with pytest.raises(ConfigVersionError, match=message):
        PreTrainedConfig.from_pretrained(saved(tmp_path, config_version=version))


def test_a_current_config_loads_as_saved(tmp_path: Path) -> None:
    cfg = MattDiffConfig(sample_temperature=0.7, clearance_input=False)
    cfg._save_pretrained(tmp_path)
    assert json.loads((tmp_path / "config.json").read_text())["config_version"] == CONFIG_VERSION
    assert PreTrainedConfig.from_pretrained(tmp_path) == cfg
    # A removed field in a current config is not migrated away: draccus names it.
    config = json.loads((tmp_path / "config.json").read_text())
    (tmp_path / "config.json").write_text(json.dumps({**config, "safe_tie_break": "motion"}))
    with pytest.raises(DecodingError, match="safe_tie_break"):
        PreTrainedConfig.from_pretrained(tmp_path)


def test_an_old_version_is_not_built_directly() -> None:
    with pytest.raises(ValueError, match=r"MattDiffConfig\.config_version must be 2 .*got 1"):
        MattDiffConfig(config_version=1)
    with pytest.raises(ValueError, match=r"MattBcConfig\.config_version must be 2"):
        MattBcConfig(config_version=1)


def test_a_version_1_matt_bc_config_drops_its_fast_kernels_switch(tmp_path: Path) -> None:
    config = {**draccus.encode(MattBcConfig(), PreTrainedConfig), "fast_kernels": True}
    del config["config_version"]
    (tmp_path / "config.json").write_text(json.dumps(config))
    assert PreTrainedConfig.from_pretrained(tmp_path) == MattBcConfig()


def test_a_hub_config_is_migrated(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[dict[str, Any]] = []

    def download(**kwargs: Any) -> str:
        calls.append(kwargs)
        return str(SHIPPED_V1 / kwargs["filename"])

    monkeypatch.setattr(saved_config_migration, "hf_hub_download", download)
    cfg = PreTrainedConfig.from_pretrained("someone/matt_diff_model", revision="v1")
    assert cfg == PreTrainedConfig.from_pretrained(SHIPPED)
    assert calls == [{"repo_id": "someone/matt_diff_model", "filename": "config.json", "revision": "v1"}]


def test_a_saved_train_config_migrates_its_policy(tmp_path: Path) -> None:
    # --config_path=<run>/checkpoints/<step>/pretrained_model/train_config.json, as --resume reads it. The
    # shipped model was trained before its sampling fields existed: they get the version-1 defaults.
    cfg = TrainPipelineConfig.from_pretrained(SHIPPED_V1 / "train_config.json")
    trained = replace(
        PreTrainedConfig.from_pretrained(SHIPPED), sample_temperature=1.0, safe_identify_momentum=False
    )
    assert cfg.policy == trained
    # The shipped train_config.json, re-saved at the current version, holds the same policy.
    assert TrainPipelineConfig.from_pretrained(SHIPPED / "train_config.json").policy == trained
    train = json.loads((SHIPPED_V1 / "train_config.json").read_text())
    train["policy"]["safe_tie_break"] = "draw"
    (tmp_path / "train_config.json").write_text(json.dumps(train))
    with pytest.raises(DecodingError, match="safe_tie_break='draw'"):
        TrainPipelineConfig.from_pretrained(tmp_path / "train_config.json")


def test_presets_and_flags_get_the_current_version() -> None:
    dataset = ["--dataset.repo_id=local/matt_expert"]
    preset = TrainPipelineConfig.from_pretrained(preset_path("cpu"), cli_args=dataset).policy
    flags = draccus.parse(TrainPipelineConfig, args=["--policy.type=matt_diff", *dataset]).policy
    assert preset == flags == MattDiffConfig()
    assert flags.clearance_input and flags.sample_temperature == 0.15


def test_lerobot_eval_policy_path_loads_a_version_1_model(monkeypatch: pytest.MonkeyPatch) -> None:
    args = [f"--policy.path={SHIPPED_V1}", "--env.type=matt_tracking"]
    monkeypatch.setattr(sys, "argv", ["lerobot-eval", *args])  # EvalPipelineConfig re-reads the path
    cfg = draccus.parse(EvalPipelineConfig, args=parser.filter_path_args(["policy"], args))
    assert cfg.policy == replace(PreTrainedConfig.from_pretrained(SHIPPED), pretrained_path=SHIPPED_V1)
