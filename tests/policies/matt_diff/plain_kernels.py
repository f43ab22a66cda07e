"""The plain implementations of what the policy computes the fast way: the reference of the equivalence
tests (``tests/policies/matt_diff/test_modeling_matt_diff.py``, ``encoders/test_map_encoder.py``).

* the map stem: decode the ego map, average-pool it, apply the input affine, then the first stage's
  convolution (``MapEncoder.stem`` pools integer codes before decoding and folds the affine into the
  convolution);
* the U-Net's activation: torch's ``nn.Mish`` (``fast_mish.FastMish`` computes it from one exponential).

Both are equal to the fast path to float32 rounding; ``OPEN_LOOP_ATOL`` is the tolerance the tests
grant the open-loop action chunks (normalised actions in [-1, 1]).
"""

from __future__ import annotations

import types

import torch.nn.functional as F
from torch import Tensor, nn

from lerobot_matt.dataset_builders.features import decode_ego_map
from lerobot_matt.policies.matt_diff.encoders import MapEncoder
from lerobot_matt.policies.matt_diff.fast_mish import FastMish

# Measured: the tiny and the shipped policies move by about 1e-6; a changed model moves far more.
OPEN_LOOP_ATOL = 1e-5


def plain_stem(encoder: MapEncoder, ego_map: Tensor) -> Tensor:
    """``MapEncoder.stem`` the long way: ego_map (N, C, S, S) -> the first stage's features."""
    x = F.avg_pool2d(decode_ego_map(ego_map), encoder.config.input_pool)
    return encoder.stages[0](x * encoder.in_scale + encoder.in_bias)  # type: ignore[no-any-return]


def use_plain_kernels[M: nn.Module](module: M) -> M:
    """Switch ``module`` (a policy, a model, an encoder) to the plain kernels in place; the parameters
    and the state dict are unchanged."""
    for encoder in module.modules():
        if isinstance(encoder, MapEncoder):
            encoder.stem = types.MethodType(plain_stem, encoder)  # type: ignore[method-assign]
    for parent in module.modules():
        for name, child in parent.named_children():
            if isinstance(child, FastMish):
                setattr(parent, name, nn.Mish())
    return module
