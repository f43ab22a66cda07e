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

Where it runs: ``lerobot_matt/compat/saved_config_migration.py`` hooks ``migrate`` into LeRobot's two
loaders of saved configs (installed when a MATT configuration module is imported).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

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
