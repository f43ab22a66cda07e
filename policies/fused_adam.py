"""LeRobot's Adam on torch's fused kernel (``--optimizer.type=adam_fused``, the matt_diff preset).

torch picks the fused or multi-tensor Adam only on CUDA; on CPU it loops over the parameter tensors with
about ten small ops each. The cpu preset has 162 parameter tensors, and that loop measured 17 ms of a
training step on the 2-core box against 4 ms fused (``docs/policy.md``, "Training speed"). The update is
the same Adam (tests/policies/test_fused_adam.py pins it to the loop to float rounding).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from lerobot.optim.optimizers import AdamConfig, OptimizerConfig, OptimizerParams


@OptimizerConfig.register_subclass("adam_fused")
@dataclass
class FusedAdamConfig(AdamConfig):
    """AdamConfig's fields and defaults; ``build`` asks torch for its fused kernel (CPU and CUDA)."""

    def build(self, params: OptimizerParams) -> torch.optim.Optimizer:
        kwargs = asdict(self)
        kwargs.pop("grad_clip_norm")  # applied by lerobot-train, not an Adam argument
        return torch.optim.Adam(params, fused=True, **kwargs)
