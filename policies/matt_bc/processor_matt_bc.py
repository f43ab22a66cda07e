"""Pre/post-processors of the BC baseline: the matt_diff rules (LeRobot's default pipeline, rename ->
batch -> device -> normalise; unnormalise -> cpu, with ``config.unnormalized_keys`` never normalised).

The exclusion is stored in the saved ``policy_preprocessor.json`` (``normalize_observation_keys``), so a
checkpoint reloads with the same normalisation it was trained with. Unlike LeRobot's default (which
silently skips a key without stats), given stats must cover every normalised feature: BC's MSE is taken
in normalised action units, so unnormalised actions would change the loss scale without any warning.
"""

from __future__ import annotations

from typing import Any

import torch
from lerobot.configs import NormalizationMode
from lerobot.processor import NormalizerProcessorStep, PolicyAction, PolicyProcessorPipeline
from lerobot.processor.factory import make_default_policy_processor_steps, make_policy_processor_pipelines

from lerobot_matt.policies.matt_bc.configuration_matt_bc import MattBcConfig

_STAT_NAMES = {
    NormalizationMode.MIN_MAX: ("min", "max"),
    NormalizationMode.MEAN_STD: ("mean", "std"),
    NormalizationMode.QUANTILES: ("q01", "q99"),
    NormalizationMode.QUANTILE10: ("q10", "q90"),
}


def normalized_keys(config: MattBcConfig) -> set[str]:
    """Input keys the preprocessor normalises (every input feature not in ``unnormalized_keys``)."""
    keep_raw = set(config.unnormalized_keys)
    return {k for k in (config.input_features or {}) if k not in keep_raw}


def check_stats(config: MattBcConfig, dataset_stats: dict[str, dict[str, Any]]) -> None:
    """Raise ValueError naming every normalised feature whose stats are missing."""
    features = {**(config.input_features or {}), **(config.output_features or {})}
    wanted = normalized_keys(config) | set(config.output_features or {})
    problems = []
    for key in sorted(wanted):
        mode = config.normalization_mapping.get(features[key].type.value, NormalizationMode.IDENTITY)
        names = _STAT_NAMES.get(NormalizationMode(mode), ())
        missing = [n for n in names if n not in dataset_stats.get(key, {})]
        if missing:
            problems.append(f"'{key}' ({NormalizationMode(mode).value}) lacks {missing}")
    if problems:
        raise ValueError("MattBc processors: dataset stats incomplete: " + "; ".join(problems))


def make_matt_bc_pre_post_processors(
    config: MattBcConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """Builds (preprocessor, postprocessor); actions are min-max normalised to [-1, 1].

    ``dataset_stats=None`` builds the pipelines without statistics (their state is then loaded from a
    checkpoint by ``PolicyProcessorPipeline.from_pretrained``).
    """
    if dataset_stats is not None:
        check_stats(config, dataset_stats)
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
