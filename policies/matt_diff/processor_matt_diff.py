"""Pre/post-processors of MATT-Diff (found by LeRobot's factory by naming convention): the shared MATT
pipeline of ``policies/matt_diff/normalization.py``. By default nothing is normalised: the observations
are all in ``unnormalized_keys`` and the actions (env fractions of max_step) are IDENTITY."""

from __future__ import annotations

from typing import Any

import torch
from lerobot.processor import PolicyAction, PolicyProcessorPipeline

from lerobot_matt.policies.matt_diff.configuration_matt_diff import MattDiffConfig
from lerobot_matt.policies.matt_diff.normalization import make_matt_pre_post_processors


def make_matt_diff_pre_post_processors(
    config: MattDiffConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """Builds (preprocessor, postprocessor); raises naming a normalised key whose stats are missing."""
    return make_matt_pre_post_processors(config, dataset_stats, owner="MattDiff")
