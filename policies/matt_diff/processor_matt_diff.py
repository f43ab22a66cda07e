"""Pre/post-processors of the MATT policies: LeRobot's default pipeline (rename -> batch -> device ->
normalise; unnormalise -> cpu) with ``config.unnormalized_keys`` never normalised.
``make_matt_diff_pre_post_processors`` is found by LeRobot's factory by naming convention; matt_bc's
``processor_matt_bc`` builds the same pipeline with ``make_matt_pre_post_processors``. By default
matt_diff normalises nothing: the observations are all in ``unnormalized_keys`` and the actions (env
fractions of max_step) are IDENTITY.

The exclusion is stored in the saved ``policy_preprocessor.json`` (``normalize_observation_keys``), so a
checkpoint reloads with the same normalisation it was trained with. Unlike LeRobot's default (which
silently skips a key without stats), given stats must cover every normalised feature: an error names the
key, since a silently unnormalised feature (BC's actions, in whose units the MSE is taken) would change
what the policy learns without any warning.
"""

from __future__ import annotations

from typing import Any, Protocol

import torch
from lerobot.configs import NormalizationMode, PolicyFeature
from lerobot.processor import NormalizerProcessorStep, PolicyAction, PolicyProcessorPipeline
from lerobot.processor.factory import make_default_policy_processor_steps, make_policy_processor_pipelines

from lerobot_matt.policies.matt_diff.configuration_matt_diff import MattDiffConfig

_STAT_NAMES = {
    NormalizationMode.MIN_MAX: ("min", "max"),
    NormalizationMode.MEAN_STD: ("mean", "std"),
    NormalizationMode.QUANTILES: ("q01", "q99"),
    NormalizationMode.QUANTILE10: ("q10", "q90"),
}


class NormalizedConfig(Protocol):
    """The config fields the processors read."""

    input_features: dict[str, PolicyFeature] | None
    output_features: dict[str, PolicyFeature] | None
    normalization_mapping: dict[str, NormalizationMode]
    unnormalized_keys: tuple[str, ...]


def normalized_keys(config: NormalizedConfig) -> set[str]:
    """Input keys the preprocessor normalises (every input feature not in ``unnormalized_keys``)."""
    keep_raw = set(config.unnormalized_keys)
    return {k for k in (config.input_features or {}) if k not in keep_raw}


def check_stats(config: NormalizedConfig, dataset_stats: dict[str, dict[str, Any]], owner: str) -> None:
    """Raise ValueError naming every normalised feature whose stats are missing."""
    features = {**(config.input_features or {}), **(config.output_features or {})}
    wanted = normalized_keys(config) | set(config.output_features or {})
    problems = []
    for key in sorted(wanted):
        mode = NormalizationMode(
            config.normalization_mapping.get(features[key].type.value, NormalizationMode.IDENTITY)
        )
        missing = [n for n in _STAT_NAMES.get(mode, ()) if n not in dataset_stats.get(key, {})]
        if missing:
            problems.append(f"'{key}' ({mode.value}) lacks {missing}")
    if problems:
        raise ValueError(f"{owner} processors: dataset stats incomplete: " + "; ".join(problems))


def make_matt_pre_post_processors(
    config: Any,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None,
    owner: str,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """Builds (preprocessor, postprocessor) of a MATT policy config (``owner`` names it in errors).

    ``dataset_stats=None`` builds the pipelines without statistics (their state is then loaded from a
    checkpoint by ``PolicyProcessorPipeline.from_pretrained``).
    """
    if dataset_stats is not None:
        check_stats(config, dataset_stats, owner)
    steps = make_default_policy_processor_steps(config, dataset_stats)
    normalize = NormalizerProcessorStep(
        features={**(config.input_features or {}), **(config.output_features or {})},
        norm_map=config.normalization_mapping,
        stats=dataset_stats,
        normalize_observation_keys=normalized_keys(config),
    )
    return make_policy_processor_pipelines(
        input_steps=[steps.rename_observations, steps.add_batch_dim, steps.to_device, normalize],
        output_steps=[steps.unnormalize, steps.to_cpu],
    )


def make_matt_diff_pre_post_processors(
    config: MattDiffConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """Builds (preprocessor, postprocessor); raises naming a normalised key whose stats are missing."""
    return make_matt_pre_post_processors(config, dataset_stats, owner="MattDiff")
