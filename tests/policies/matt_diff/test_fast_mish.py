import pytest
import torch
import torch.nn.functional as F
from lerobot.policies.diffusion.modeling_diffusion import DiffusionConditionalUnet1d
from torch import nn

from lerobot_matt.policies.matt_diff.fast_mish import MIN_ELEMENTS, FastMish, mish, replace_mish


def _inputs(dtype: torch.dtype) -> torch.Tensor:
    # Both tails (exp underflow, the clamp at 20), the region around 0 and random values, above the
    # size at which the exp-based kernel is used.
    x = torch.cat([torch.linspace(-120.0, 120.0, 24_001, dtype=dtype), torch.randn(8192, dtype=dtype) * 4])
    assert x.numel() >= MIN_ELEMENTS
    return x


# Values to a few float32 ulps; the gradient combines three rounded terms (up to about 7 ulps of |grad|).
@pytest.mark.parametrize(
    ("dtype", "tol", "grad_tol"), [(torch.float32, 1e-6, 1e-5), (torch.float64, 1e-13, 1e-12)]
)
def test_equals_torch_mish_and_its_gradient(dtype: torch.dtype, tol: float, grad_tol: float) -> None:
    x = _inputs(dtype)
    a, b = x.clone().requires_grad_(), x.clone().requires_grad_()
    ya, yb = F.mish(a), mish(b)
    torch.testing.assert_close(yb, ya, rtol=tol, atol=tol)
    g = torch.randn_like(x)
    ya.backward(g)
    yb.backward(g)
    assert b.grad is not None and a.grad is not None
    torch.testing.assert_close(b.grad, a.grad, rtol=grad_tol, atol=grad_tol)


def test_no_grad_and_small_tensors_give_the_same_values() -> None:
    x = _inputs(torch.float32)
    with torch.no_grad():
        torch.testing.assert_close(mish(x), F.mish(x), rtol=1e-6, atol=1e-6)
    small = torch.randn(MIN_ELEMENTS - 1)
    assert torch.equal(mish(small), F.mish(small))  # below the crossover torch's own kernel runs


def test_input_is_not_modified() -> None:
    x = _inputs(torch.float32)
    before = x.clone()
    mish(x.requires_grad_()).sum().backward()
    assert torch.equal(x.detach(), before)


def test_replace_mish_swaps_every_module_and_keeps_the_state_dict(make_config) -> None:  # type: ignore[no-untyped-def]
    config = make_config()
    torch.manual_seed(0)
    unet = DiffusionConditionalUnet1d(config, global_cond_dim=12)
    n_mish = sum(isinstance(m, nn.Mish) for m in unet.modules())
    keys = list(unet.state_dict())
    x = torch.randn(64, config.horizon, 2)
    t = torch.randint(0, 100, (64,))
    cond = torch.randn(64, 12)
    before = unet(x, t, global_cond=cond)
    assert replace_mish(unet) == n_mish > 0
    assert not any(isinstance(m, nn.Mish) for m in unet.modules())
    assert sum(isinstance(m, FastMish) for m in unet.modules()) == n_mish
    assert list(unet.state_dict()) == keys
    torch.testing.assert_close(unet(x, t, global_cond=cond), before, rtol=1e-5, atol=1e-5)
