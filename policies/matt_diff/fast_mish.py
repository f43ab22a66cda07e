"""Mish from one exponential, with a precomputed derivative (``MattDiffModel`` swaps it into the U-Net).

LeRobot's U-Net applies ``nn.Mish`` 13 times per denoising pass. On CPU torch computes it as
``x * tanh(softplus(x))`` with two slow transcendental kernels: 0.33 ms forward and 0.79 ms forward +
backward for a (32, 128, 8) activation on one thread, against 0.13 and 0.37 ms here (2026-12-20).
With e = exp(x), tanh(softplus(x)) = ((1 + e)^2 - 1) / ((1 + e)^2 + 1) = n / (n + 2), n = e (e + 2),
so one exponential and a few in-place multiplies give the same function. Below ``MIN_ELEMENTS`` the
dispatch of those ops costs more than torch's kernel saves, so small tensors use torch's.

Invariants (tests/policies/matt_diff/test_fast_mish.py): equal to ``torch.nn.functional.mish`` and its
gradient to float32 rounding for every finite input; no parameters, so swapping the modules leaves a
checkpoint's ``state_dict`` unchanged.
"""

from __future__ import annotations

from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor, nn

# Beyond this tanh(softplus(x)) is 1 in float32 (1 - 2 e^-2x), and exp(2x) would overflow.
_CLAMP = 20.0
# Measured crossover on one thread: at 8192 elements this is faster, at 1024 torch's kernel is.
MIN_ELEMENTS = 4096


def _exp_and_tanh_softplus(x: Tensor) -> tuple[Tensor, Tensor]:
    """x -> (e, t): e = exp(min(x, 20)), t = tanh(softplus(x)) = n / (n + 2), n = e (e + 2)."""
    e = x.clamp(max=_CLAMP).exp_()
    n = (e + 2.0).mul_(e)
    t = n + 2.0
    torch.div(n, t, out=t)
    return e, t


class _MishFunction(torch.autograd.Function):
    @staticmethod
    def forward(ctx: Any, x: Tensor) -> Tensor:
        e, t = _exp_and_tanh_softplus(x)
        # d/dx x tanh(sp(x)) = t + x (1 - t^2) sigmoid(x), sigmoid(x) = e / (1 + e); saved as one tensor.
        sigmoid = e.div_(e + 1.0)
        ctx.save_for_backward((t * t).neg_().add_(1.0).mul_(sigmoid).mul_(x).add_(t))
        return t.mul_(x)

    @staticmethod
    def backward(ctx: Any, grad: Tensor) -> Tensor:
        (derivative,) = ctx.saved_tensors
        return grad * derivative


def mish(x: Tensor) -> Tensor:
    """x * tanh(softplus(x)), elementwise, any shape."""
    if x.numel() < MIN_ELEMENTS:
        return F.mish(x)
    if torch.is_grad_enabled() and x.requires_grad:
        return _MishFunction.apply(x)  # type: ignore[no-any-return]
    _, t = _exp_and_tanh_softplus(x)
    return t.mul_(x)


class FastMish(nn.Module):
    """Drop-in for ``nn.Mish`` (no parameters, the same function)."""

    def forward(self, x: Tensor) -> Tensor:
        return mish(x)


def replace_mish(module: nn.Module) -> int:
    """Swaps every ``nn.Mish`` inside ``module`` for ``FastMish`` in place; returns how many."""
    swapped = 0
    for parent in module.modules():
        for name, child in parent.named_children():
            if isinstance(child, nn.Mish):
                setattr(parent, name, FastMish())
                swapped += 1
    return swapped
