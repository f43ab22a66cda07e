"""A compact Performer (Choromanski et al., ICLR 2021): FAVOR+ linear attention with positive
orthogonal random features, in pre-LN transformer blocks.

Written here (about 100 lines, tested against exact softmax attention in tests/policies/) rather than
adding a Performer library as a dependency.

Shapes: ``N`` sequences, ``L`` tokens, ``D`` model width, ``H`` heads, ``d = D / H``, ``M`` random features.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from einops import rearrange
from torch import Tensor, nn

from lerobot_matt.envs.world import validation as check


@dataclass(frozen=True)
class PerformerConfig:
    """Sizes of a Performer stack.

    dim: model width D. n_heads: H (D % H == 0). n_layers: number of blocks. n_features: M random
    features per head. mlp_ratio: hidden width of the MLP is ``mlp_ratio * D``. dropout: on the attention
    output and the MLP.
    """

    dim: int = 256
    n_heads: int = 8
    n_layers: int = 6
    n_features: int = 128
    mlp_ratio: float = 4.0
    dropout: float = 0.0

    def __post_init__(self) -> None:
        check.attention_sizes(self, "dim", "n_heads", "n_layers", "n_features", "mlp_ratio")


def orthogonal_gaussian_matrix(n_features: int, dim: int, generator: torch.Generator | None = None) -> Tensor:
    """(M, d) matrix whose rows are orthogonal within blocks of d and have chi(d)-distributed norms,
    so each row is marginally N(0, I_d) (FAVOR+'s orthogonal random features)."""
    blocks = []
    for _ in range(math.ceil(n_features / dim)):
        gauss = torch.randn(dim, dim, generator=generator)
        q, _ = torch.linalg.qr(gauss)
        blocks.append(q.T)
    w = torch.cat(blocks, dim=0)[:n_features]
    norms = torch.randn(n_features, dim, generator=generator).norm(dim=1, keepdim=True)
    return w * norms


def positive_random_features(x: Tensor, proj: Tensor, is_query: bool, eps: float = 1e-6) -> Tensor:
    """phi(x) = exp(w.x - |x|^2 / 2) / sqrt(M) for x (N, H, L, d) already scaled by d^-1/4; proj (M, d).

    A max is subtracted for stability: per query row (cancels in the row normaliser) and one shared
    constant over all keys of a sequence (cancels between numerator and denominator).
    """
    wx = torch.einsum("nhld,md->nhlm", x, proj)
    sq = (x**2).sum(dim=-1, keepdim=True) / 2
    if is_query:
        stab = wx.amax(dim=-1, keepdim=True)
    else:
        stab = wx.amax(dim=(-2, -1), keepdim=True)
    return (torch.exp(wx - sq - stab.detach()) + eps) / math.sqrt(proj.shape[0])


def favor_attention(q: Tensor, k: Tensor, v: Tensor, proj: Tensor) -> Tensor:
    """Approximates softmax(q k^T / sqrt(d)) v in O(L M d). q, k, v (N, H, L, d) -> (N, H, L, d)."""
    scale = q.shape[-1] ** -0.25
    phi_q = positive_random_features(q * scale, proj, is_query=True)  # (N, H, L, M)
    phi_k = positive_random_features(k * scale, proj, is_query=False)  # (N, H, L, M)
    kv = torch.einsum("nhlm,nhle->nhme", phi_k, v)  # (N, H, M, d)
    normaliser = torch.einsum("nhlm,nhm->nhl", phi_q, phi_k.sum(dim=2))  # (N, H, L)
    out = torch.einsum("nhlm,nhme->nhle", phi_q, kv)
    return out / normaliser.unsqueeze(-1)


class FavorSelfAttention(nn.Module):
    """Multi-head self-attention with FAVOR+. x (N, L, D) -> (N, L, D).

    The random projection is a persistent buffer (saved with the checkpoint, so a reloaded model gives the
    same outputs); ``redraw_features`` draws a new one.
    """

    def __init__(self, dim: int, n_heads: int, n_features: int, dropout: float = 0.0) -> None:
        super().__init__()
        self.n_heads = n_heads
        self.head_dim = dim // n_heads
        self.qkv = nn.Linear(dim, 3 * dim, bias=False)
        self.out = nn.Linear(dim, dim)
        self.drop = nn.Dropout(dropout)
        self.register_buffer("proj", orthogonal_gaussian_matrix(n_features, self.head_dim))
        self.proj: Tensor

    @torch.no_grad()
    def redraw_features(self, generator: torch.Generator | None = None) -> None:
        self.proj.copy_(orthogonal_gaussian_matrix(self.proj.shape[0], self.head_dim, generator))

    def forward(self, x: Tensor) -> Tensor:
        q, k, v = rearrange(self.qkv(x), "n l (three h d) -> three n h l d", three=3, h=self.n_heads)
        attn = favor_attention(q, k, v, self.proj)
        return self.drop(self.out(rearrange(attn, "n h l d -> n l (h d)")))


class PerformerBlock(nn.Module):
    """Pre-LN block: x + Attn(LN(x)), then x + MLP(LN(x)). x (N, L, D) -> (N, L, D)."""

    def __init__(self, config: PerformerConfig) -> None:
        super().__init__()
        hidden = int(config.mlp_ratio * config.dim)
        self.norm1 = nn.LayerNorm(config.dim)
        self.attn = FavorSelfAttention(config.dim, config.n_heads, config.n_features, config.dropout)
        self.norm2 = nn.LayerNorm(config.dim)
        self.mlp = nn.Sequential(
            nn.Linear(config.dim, hidden),
            nn.GELU(),
            nn.Linear(hidden, config.dim),
            nn.Dropout(config.dropout),
        )

    def forward(self, x: Tensor) -> Tensor:
        x = x + self.attn(self.norm1(x))
        return x + self.mlp(self.norm2(x))


class Performer(nn.Module):
    """A stack of ``n_layers`` Performer blocks and a final LayerNorm. x (N, L, D) -> (N, L, D)."""

    def __init__(self, config: PerformerConfig) -> None:
        super().__init__()
        self.config = config
        self.blocks = nn.ModuleList([PerformerBlock(config) for _ in range(config.n_layers)])
        self.norm = nn.LayerNorm(config.dim)

    def forward(self, x: Tensor) -> Tensor:
        for block in self.blocks:
            x = block(x)
        return self.norm(x)
