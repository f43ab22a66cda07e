"""Saved MATT policy configs migrate when LeRobot loads them (``PreTrainedConfig.from_pretrained``, and the
draccus decoding of ``TrainPipelineConfig``).

What it changes: ``PreTrainedConfig.from_pretrained`` (``lerobot.configs.policies``) is wrapped, and a
draccus decoder is registered for ``TrainPipelineConfig`` (``lerobot.configs.train``). Written against
lerobot 0.6.1 (draccus 0.10).

Why: a MATT ``config.json`` or ``train_config.json`` saved by an older version of this plugin names
fields that were removed (``fast_kernels``, ``safe_tie_break``, ...) and lacks fields whose default
changed. LeRobot decodes a saved config with draccus, which refuses an unknown field, and has no hook of
its own to migrate a saved config; draccus has no per-class hook that keeps the ``--policy.type`` flags
working either (a class with a custom decoder cannot be a draccus choice). So the two entry points are
wrapped, and each hands the dict to ``policies/matt_diff/config_migration.py``'s ``migrate`` first:

* ``PreTrainedConfig.from_pretrained`` (``--policy.path`` of lerobot-train and lerobot-eval,
  ``<Policy>.from_pretrained``) reads ``config.json``: a MATT config is migrated (no ``config_version``:
  version 1) and handed to LeRobot's own loader, command-line overrides included; any other config goes
  to LeRobot untouched;
* ``TrainPipelineConfig`` (``--config_path=.../train_config.json``, ``--resume``) is decoded through the
  registered decoder, which migrates its MATT ``policy``. Presets and ``--policy.type`` flags are decoded
  there too and are not saves: a policy dict without ``config_version`` counts as a version-1 save only
  when it holds ``input_features``, which ``save_pretrained`` always writes and a preset or the command
  line never sets.

Waits for: a saved-config migration hook in LeRobot (per-policy versioning of ``config.json``): no
upstream issue found; filed-as: none. Delete this module when LeRobot migrates or tolerates an older
policy's saved config through the policy's own config class:
``tests/compat/test_saved_config_migration_expiry.py`` fails then.

Installed when a MATT configuration module (``configuration_matt_diff``, ``configuration_matt_bc``) is
imported, so every process that can decode a MATT config has it.
"""

from __future__ import annotations

import json
import tempfile
from collections.abc import Sequence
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

from lerobot_matt.policies.matt_diff.config_migration import (
    CONFIG_VERSION,
    MIGRATED_TYPES,
    SAVED_MARKER,
    UNVERSIONED,
    ConfigVersionError,
    migrate,
)

_HUB_KWARGS = (
    "force_download",
    "resume_download",
    "proxies",
    "token",
    "cache_dir",
    "local_files_only",
    "revision",
)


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


def apply() -> None:
    """Hook ``migrate`` into LeRobot's two loaders of saved configs (idempotent)."""
    if is_installed():
        return
    setattr(PreTrainedConfig, "from_pretrained", classmethod(_from_pretrained))  # noqa: B010
    draccus.decode.register(TrainPipelineConfig, _decode_train_config)
    # A decoding function built before the registration would bypass it.
    get_decoding_fn.cache_clear()


def remove() -> None:
    """Restore LeRobot's own loaders (the expiry test)."""
    setattr(PreTrainedConfig, "from_pretrained", classmethod(_lerobot_from_pretrained))  # noqa: B010
    draccus.decode.register(
        TrainPipelineConfig, lambda raw, path=(): decode_dataclass(TrainPipelineConfig, raw, path)
    )
    get_decoding_fn.cache_clear()


def is_installed() -> bool:
    """Whether ``PreTrainedConfig.from_pretrained`` is the migrating wrapper."""
    return getattr(PreTrainedConfig.from_pretrained, "__func__", None) is _from_pretrained
