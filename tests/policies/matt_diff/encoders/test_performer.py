import math

import pytest
import torch

from lerobot_matt.policies.matt_diff.encoders import (
    FavorSelfAttention,
    Performer,
    PerformerConfig,
    favor_attention,
)
from lerobot_matt.policies.matt_diff.encoders.performer import orthogonal_gaussian_matrix


def softmax_attention(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    scores = torch.einsum("nhld,nhmd->nhlm", q, k) / math.sqrt(q.shape[-1])
    return torch.einsum("nhlm,nhmd->nhld", scores.softmax(dim=-1), v)


def relative_error(n_features: int, seed: int) -> tuple[float, float]:
    """(FAVOR+ error, error of plain uniform attention) relative to exact softmax attention."""
    gen = torch.Generator().manual_seed(seed)
    n, h, length, d = 2, 2, 32, 16
    # Scale 0.5 keeps |q|^2 / sqrt(d) ~ 1 as after LayerNorm; FAVOR+'s variance grows like exp(|q + k|^2).
    q, k = (0.5 * torch.randn(n, h, length, d, generator=gen) for _ in range(2))
    v = torch.randn(n, h, length, d, generator=gen)
    proj = orthogonal_gaussian_matrix(n_features, d, generator=gen)
    exact = softmax_attention(q, k, v)
    approx = favor_attention(q, k, v, proj)
    uniform = v.mean(dim=2, keepdim=True).expand_as(v)
    return float((approx - exact).norm() / exact.norm()), float((uniform - exact).norm() / exact.norm())


def test_favor_approximates_softmax_attention() -> None:
    errors, baseline = zip(*(relative_error(512, seed) for seed in range(10)), strict=True)
    # Monte-Carlo estimator: the mean error over 10 draws must be small (measured ~0.10) and clearly
    # better than ignoring the keys (uniform attention, ~0.23).
    mean_err = sum(errors) / len(errors)
    assert mean_err < 0.15
    assert mean_err < 0.6 * sum(baseline) / len(baseline)


def test_favor_error_shrinks_with_more_features() -> None:
    few = sum(relative_error(16, s)[0] for s in range(10))
    many = sum(relative_error(1024, s)[0] for s in range(10))
    assert many < 0.5 * few


def test_orthogonal_features_are_orthogonal_within_blocks() -> None:
    w = orthogonal_gaussian_matrix(16, 16, generator=torch.Generator().manual_seed(0))
    gram = w @ w.T
    off_diag = gram - torch.diag(torch.diag(gram))
    assert off_diag.abs().max() < 1e-3 * torch.diag(gram).max()
    assert orthogonal_gaussian_matrix(40, 16).shape == (40, 16)


def test_favor_is_stable_for_large_inputs() -> None:
    gen = torch.Generator().manual_seed(0)
    q, k, v = (30 * torch.randn(1, 1, 8, 8, generator=gen) for _ in range(3))
    out = favor_attention(q, k, v, orthogonal_gaussian_matrix(32, 8, generator=gen))
    assert torch.isfinite(out).all()


def test_performer_shapes_and_buffer_saved() -> None:
    cfg = PerformerConfig(dim=32, n_heads=4, n_layers=2, n_features=16)
    model = Performer(cfg)
    x = torch.randn(3, 10, 32)
    assert model(x).shape == (3, 10, 32)
    attn = model.blocks[0].attn
    assert isinstance(attn, FavorSelfAttention)
    assert any(k.endswith("attn.proj") for k in model.state_dict())
    before = attn.proj.clone()
    attn.redraw_features(torch.Generator().manual_seed(1))
    assert not torch.equal(before, attn.proj)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"dim": 30, "n_heads": 4}, "dim"), ({"n_features": 0}, "n_features"), ({"dropout": 1.0}, "dropout")],
)
def test_performer_config_validation(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        PerformerConfig(**kwargs)
