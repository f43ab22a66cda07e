"""Pre/post-processors of MATT-Diff: LeRobot's default pipeline (rename -> batch -> device -> normalise;
unnormalise -> cpu) with ``config.unnormalized_keys`` excluded from normalisation.

The exclusion is stored in the saved ``policy_preprocessor.json`` (``normalize_observation_keys``), so a
checkpoint reloads with the same normalisation it was trained with.
"""

from __future__ import annotations

from typing import Any

import torch
from lerobot.processor import NormalizerProcessorStep, PolicyAction, PolicyProcessorPipeline
from lerobot.processor.factory import make_default_policy_processor_steps, make_policy_processor_pipelines

from lerobot_matt.policies.matt_diff.configuration_matt_diff import MattDiffConfig


def make_matt_diff_pre_post_processors(
    config: MattDiffConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """Builds (preprocessor, postprocessor); actions are min-max normalised to [-1, 1]."""
    steps = make_default_policy_processor_steps(config, dataset_stats)
    keep_raw = set(config.unnormalized_keys)
    normalize = NormalizerProcessorStep(
        features={**config.input_features, **config.output_features},
        norm_map=config.normalization_mapping,
        stats=dataset_stats,
        normalize_observation_keys={k for k in config.input_features if k not in keep_raw},
    )
    return make_policy_processor_pipelines(
        input_steps=[steps.rename_observations, steps.add_batch_dim, steps.to_device, normalize],
        output_steps=[steps.unnormalize, steps.to_cpu],
    )
