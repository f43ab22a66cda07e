"""Pre/post-processors of the BC baseline (found by LeRobot's factory by naming convention): the shared
MATT pipeline of ``policies/matt_diff/processor_matt_diff.py``. Actions are min-max normalised to [-1, 1], and
BC's MSE is taken in those units."""

from __future__ import annotations

from typing import Any

import torch
from lerobot.processor import PolicyAction, PolicyProcessorPipeline

from lerobot_matt.policies.matt_bc.configuration_matt_bc import MattBcConfig
from lerobot_matt.policies.matt_diff.processor_matt_diff import make_matt_pre_post_processors


def make_matt_bc_pre_post_processors(
    config: MattBcConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """Builds (preprocessor, postprocessor); raises naming a normalised key whose stats are missing."""
    return make_matt_pre_post_processors(config, dataset_stats, owner="MattBc")
