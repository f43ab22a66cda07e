"""Versions of the saved MATT policy configs (``config_version``) and the one migration that loads an
older save as the current version.

``save_pretrained`` writes every field of the version that saved the config. Version 1 is every save made
before ``config_version`` existed (its ``config.json`` has no such key). Version 2 made the recipe the
defaults and removed the experiments that did not pay off. ``migrate`` turns a saved version-1 policy
dict into a version-2 one:

* a field the save lacks gets its version-1 default (``V1_DEFAULTS``: the fields whose default changed),
  so an old model behaves as it did;
* a removed field (``V1_REMOVED``) is dropped when it holds the behaviour that remains, and refused with
  an error naming the field and the value when it asks for a removed behaviour;
* a version newer than ``CONFIG_VERSION`` is an error (a newer package saved it).

Where it runs (``install``, done when a MATT configuration module is imported): LeRobot decodes a saved
policy config with draccus, and draccus has no per-class hook that keeps the ``--policy.type`` flags
working (a class with a custom decoder cannot be a draccus choice), so the two entry points are wrapped:

* ``PreTrainedConfig.from_pretrained`` (``--policy.path`` of lerobot-train and lerobot-eval,
  ``<Policy>.from_pretrained``) reads ``config.json``: a MATT config is migrated (no ``config_version``:
  version 1) and handed to LeRobot's own loader, command-line overrides included;
* ``TrainPipelineConfig`` (``--config_path=.../train_config.json``, ``--resume``) is decoded through a
  draccus decoder registered for it, which migrates its ``policy``. Presets and ``--policy.type`` flags
  are decoded there too and are not saves: a policy dict without ``config_version`` counts as a version-1
  save only when it holds ``input_features``, which ``save_pretrained`` always writes and a preset or the
  command line never sets.
"""

from __future__ import annotations

import json
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import draccus
from draccus.parsers.decoding import decode_dataclass, get_decoding_fn
from draccus.utils import DecodingError
from huggingface_hub import hf_hub_download
from huggingface_hub.constants import CONFIG_NAME
from huggingface_hub.errors import HfHubHTTPError
from lerobot.configs.policies import PreTrainedConfig
from lerobot.configs.train import TrainPipelineConfig

CONFIG_VERSION = 2
# The version of a saved config without ``config_version``.
UNVERSIONED = 1
# The key every save_pretrained writes and no preset or command line sets (see the module docstring).
SAVED_MARKER = "input_features"

# Every value of a removed field computes the behaviour that remains.
ANY_VALUE = object()

# Version 1 -> 2, per policy type: the version-1 defaults of the fields whose default changed.
V1_DEFAULTS: dict[str, dict[str, Any]] = {
    "matt_diff": {
        "clearance_input": False,
        "sample_temperature": 1.0,
        "safe_sample_temperature": None,  # None was "the same as sample_temperature" (resolved on migration)
        "safe_identify_momentum": False,
    },
    "matt_bc": {},
}
# Version 1 -> 2, per policy type: removed field -> the value whose behaviour remains.
V1_REMOVED: dict[str, dict[str, Any]] = {
    "matt_diff": {
        # Both values computed the same functions (to float32 rounding); the fast kernels are the only ones.
        "fast_kernels": ANY_VALUE,
        "safe_robust_momentum": False,
        "safe_tie_break": "motion",
        "expert_conditioning": False,
        # Read only with expert_conditioning, which is refused when on.
        "expert_names": ANY_VALUE,
        "expert_dropout": ANY_VALUE,
        "expert_embed_dim": ANY_VALUE,
        "inference_expert": ANY_VALUE,
    },
    "matt_bc": {"fast_kernels": ANY_VALUE},
}
MIGRATED_TYPES = tuple(V1_REMOVED)
_HUB_KWARGS = (
    "force_download",
    "resume_download",
    "proxies",
    "token",
    "cache_dir",
    "local_files_only",
    "revision",
)


class ConfigVersionError(ValueError):
    """A saved config that this version cannot load as it was saved."""


@dataclass
class VersionedConfig:
    """``config_version``: the saved-config format of a MATT policy config (``CONFIG_VERSION``; older
    saves are migrated when LeRobot loads them, see the module)."""

    config_version: int = CONFIG_VERSION

    def check_config_version(self) -> None:
        if self.config_version != CONFIG_VERSION:
            raise ValueError(
                f"{type(self).__name__}.config_version must be {CONFIG_VERSION} (an older saved config is "
                f"migrated by PreTrainedConfig.from_pretrained), got {self.config_version!r}"
            )


def _v1_to_v2(policy_type: str, raw: dict[str, Any]) -> dict[str, Any]:
    removed = V1_REMOVED[policy_type]
    refused = [
        f"{name}={raw[name]!r} (only {kept!r} remains)"
        for name, kept in removed.items()
        if name in raw and kept is not ANY_VALUE and raw[name] != kept
    ]
    if refused:
        raise ConfigVersionError(
            f"{policy_type} config of config_version 1 asks for behaviour removed in version 2: "
            + "; ".join(refused)
            + ". It loads with a lerobot_policy_matt_diff from before version 2 (git history)"
        )
    out = {name: value for name, value in raw.items() if name not in removed}
    for name, value in V1_DEFAULTS[policy_type].items():
        out.setdefault(name, value)
    if policy_type == "matt_diff" and out["safe_sample_temperature"] is None:
        out["safe_sample_temperature"] = out["sample_temperature"]
    return out


_STEPS = {1: _v1_to_v2}


def migrate(policy_type: str, raw: dict[str, Any], version_if_absent: int = UNVERSIONED) -> dict[str, Any]:
    """A saved ``policy_type`` config dict (without its ``type``) -> the same config at ``CONFIG_VERSION``.

    ``version_if_absent``: the version of a dict without ``config_version``. Raises ``ConfigVersionError``
    naming the field and value for a removed behaviour, and for a version this code does not know."""
    version = raw.get("config_version", version_if_absent)
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise ConfigVersionError(f"{policy_type} config: config_version must be an int >= 1, got {version!r}")
    if version > CONFIG_VERSION:
        raise ConfigVersionError(
            f"{policy_type} config: config_version={version} is newer than this lerobot_policy_matt_diff "
            f"knows ({CONFIG_VERSION}); upgrade the package to load it"
        )
    out = dict(raw)
    while version < CONFIG_VERSION:
        out = _STEPS[version](policy_type, out)
        version += 1
    out["config_version"] = CONFIG_VERSION
    return out


def _saved_config(model_id: str, kwargs: dict[str, Any]) -> dict[str, Any] | None:
    """The ``config.json`` that LeRobot's ``from_pretrained`` would read (a local directory or the Hub's
    cached copy); None where LeRobot finds none (it then raises its own error)."""
    local = Path(model_id)
    if local.is_dir():
        path = local / CONFIG_NAME
        if not path.is_file():
            return None
    else:
        hub = {name: kwargs[name] for name in _HUB_KWARGS if name in kwargs}
        try:
            path = Path(hf_hub_download(repo_id=model_id, filename=CONFIG_NAME, **hub))
        except HfHubHTTPError:
            return None
    config = json.loads(path.read_text(encoding="utf-8"))
    return config if isinstance(config, dict) else None


_lerobot_from_pretrained = PreTrainedConfig.from_pretrained.__func__  # type: ignore[attr-defined]


def _from_pretrained(cls: type, pretrained_name_or_path: str | Path, **kwargs: Any) -> Any:
    """``PreTrainedConfig.from_pretrained`` with a MATT ``config.json`` migrated before LeRobot parses it."""
    config = _saved_config(str(pretrained_name_or_path), kwargs)
    if config is None or config.get("type") not in MIGRATED_TYPES:
        return _lerobot_from_pretrained(cls, pretrained_name_or_path, **kwargs)
    policy_type = config.pop("type")
    migrated = {"type": policy_type, **migrate(policy_type, config, UNVERSIONED)}
    rest = {name: value for name, value in kwargs.items() if name not in _HUB_KWARGS}
    with tempfile.TemporaryDirectory() as directory:
        (Path(directory) / CONFIG_NAME).write_text(json.dumps(migrated), encoding="utf-8")
        return _lerobot_from_pretrained(cls, directory, **rest)


def _decode_train_config(raw: dict[str, Any], path: Sequence[str] = ()) -> TrainPipelineConfig:
    """draccus's decoding of a ``TrainPipelineConfig`` with a saved MATT ``policy`` migrated first."""
    policy = raw.get("policy")
    if isinstance(policy, dict) and policy.get("type") in MIGRATED_TYPES:
        body = {name: value for name, value in policy.items() if name != "type"}
        version_if_absent = UNVERSIONED if SAVED_MARKER in body else CONFIG_VERSION
        try:
            body = migrate(policy["type"], body, version_if_absent)
        except ConfigVersionError as exc:
            raise DecodingError((*path, "policy"), str(exc)) from None
        raw = {**raw, "policy": {"type": policy["type"], **body}}
    return decode_dataclass(TrainPipelineConfig, raw, path)


def install() -> None:
    """Hook ``migrate`` into LeRobot's two loaders of saved configs (idempotent)."""
    if getattr(PreTrainedConfig.from_pretrained, "__func__", None) is _from_pretrained:
        return
    setattr(PreTrainedConfig, "from_pretrained", classmethod(_from_pretrained))  # noqa: B010
    draccus.decode.register(TrainPipelineConfig, _decode_train_config)
    # A decoding function built before the registration would bypass it.
    get_decoding_fn.cache_clear()
