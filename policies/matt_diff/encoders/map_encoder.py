"""Map encoder: CNN with multi-resolution features -> non-overlapping patch tokens -> linear embedding +
2-D sinusoidal positions + a learned per-resolution embedding -> Performer -> mean pooling.

Shapes: ``N`` frames (``B * T_o`` in the policy), ``C`` ego-map channels (4), ``S`` ego-map side (128),
``E`` embedding width. ``MapEncoder(cfg)(ego_map (N, C, S, S)) -> (N, E)``. The ego map is float in [0, 1]
(env) or the dataset's integer codes k = 255 * value (decoded here, bit-identical to the env's floats).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import torch
import torch.nn.functional as F
from einops import rearrange
from torch import Tensor, nn

from lerobot_matt.dataset_builders.features import EGO_LEVELS, decode_ego_map
from lerobot_matt.envs.world import validation as check
from lerobot_matt.policies.matt_diff.encoders.performer import Performer, PerformerConfig


@dataclass(frozen=True)
class MapEncoderConfig:
    """Sizes of the map encoder.

    in_channels / image_size: the ego map is (in_channels, image_size, image_size).
    input_pool: the ego map is average-pooled by this factor before the stem (1 = full resolution). The
        cpu preset uses 2 (4 px per cell instead of 2): a 4x cheaper stem; thin walls survive as partial
        values, because an average never drops a cell.
    stem_channels: output channels of the stride-2 CNN stages (stage i has side image_size / 2^(i+1)).
    token_stages: indices of the stages whose feature maps become tokens (multi-resolution).
    patch_sizes: patch side per token stage (non-overlapping).
    performer: the transformer; its ``dim`` is the embedding width E.
    """

    in_channels: int = 4
    image_size: int = 128
    input_pool: int = 1
    stem_channels: tuple[int, ...] = (128, 128, 128)
    token_stages: tuple[int, ...] = (1, 2)
    patch_sizes: tuple[int, ...] = (4, 2)
    performer: PerformerConfig = field(default_factory=PerformerConfig)

    def __post_init__(self) -> None:
        check.positive_int("MapEncoderConfig", "in_channels", self.in_channels)
        if self.input_pool < 1 or self.image_size % self.input_pool != 0:
            raise ValueError(
                f"MapEncoderConfig.input_pool={self.input_pool} must be >= 1 and divide "
                f"image_size={self.image_size}"
            )
        if not self.stem_channels or any(c <= 0 for c in self.stem_channels):
            raise ValueError(f"MapEncoderConfig.stem_channels must be positive, got {self.stem_channels}")
        if not self.token_stages or len(self.token_stages) != len(self.patch_sizes):
            raise ValueError(
                f"MapEncoderConfig.token_stages={self.token_stages} and patch_sizes={self.patch_sizes} "
                "must be non-empty and of equal length"
            )
        for stage, patch in zip(self.token_stages, self.patch_sizes, strict=True):
            if not 0 <= stage < len(self.stem_channels):
                raise ValueError(
                    f"MapEncoderConfig.token_stages contains {stage}, "
                    f"outside 0..{len(self.stem_channels) - 1}"
                )
            side = self.stage_side(stage)
            if patch <= 0 or side % patch != 0:
                raise ValueError(
                    f"MapEncoderConfig.patch_sizes: patch {patch} does not tile the {side}x{side} "
                    f"features of stage {stage} (image_size={self.image_size})"
                )

    def stage_side(self, stage: int) -> int:
        side = self.image_size // self.input_pool
        for _ in range(stage + 1):
            if side % 2 != 0:
                raise ValueError(
                    f"MapEncoderConfig.image_size={self.image_size} is not divisible by 2^{stage + 1}"
                )
            side //= 2
        return side

    @property
    def embed_dim(self) -> int:
        return self.performer.dim


def _group_norm(channels: int) -> nn.GroupNorm:
    groups = math.gcd(8, channels)
    return nn.GroupNorm(groups, channels)


class _ConvStage(nn.Module):
    """Conv3x3 stride 2 -> GN -> GELU -> depthwise Conv3x3 -> GN -> GELU.

    (N, Ci, S, S) -> (N, Co, S/2, S/2)."""

    def __init__(self, c_in: int, c_out: int) -> None:
        super().__init__()
        self.net = nn.Sequential(
            nn.Conv2d(c_in, c_out, 3, stride=2, padding=1, bias=False),
            _group_norm(c_out),
            nn.GELU(),
            nn.Conv2d(c_out, c_out, 3, padding=1, groups=c_out, bias=False),
            _group_norm(c_out),
            nn.GELU(),
        )

    def forward(self, x: Tensor) -> Tensor:
        return self.net(x)

    def forward_affine(self, x: Tensor, scale: Tensor, bias: Tensor) -> Tensor:
        """``forward(x * scale + bias)`` for per-channel scale, bias (Ci, 1, 1), with the affine folded
        into the first convolution: conv(x s + b, w) = conv(x, w s) + conv(b, w) under zero padding. The
        input then needs no gradient, which was most of the stem's backward (14.2 -> 5.3 ms for a
        training batch of 32 x 4 x 64 x 64 on one thread, 2026-12-20)."""
        conv = self.net[0]
        assert isinstance(conv, nn.Conv2d)
        weight = conv.weight * rearrange(scale, "c 1 1 -> 1 c 1 1")
        bias_map = rearrange(bias, "c 1 1 -> 1 c 1 1").expand(1, -1, *x.shape[-2:])  # (1, Ci, S, S)
        y = F.conv2d(x, weight, stride=conv.stride, padding=conv.padding)
        y = y + F.conv2d(bias_map, conv.weight, stride=conv.stride, padding=conv.padding)
        return self.net[1:](y)


def sinusoidal_positions_2d(rows: int, cols: int, dim: int) -> Tensor:
    """(rows * cols, dim) fixed 2-D sine/cosine positions, row-major; dim must be divisible by 4."""
    if dim % 4 != 0:
        raise ValueError(f"2-D sinusoidal positions need dim divisible by 4, got {dim}")
    quarter = dim // 4
    freq = 10000.0 ** (-torch.arange(quarter, dtype=torch.float32) / max(quarter - 1, 1))
    r = torch.arange(rows, dtype=torch.float32)[:, None] * freq  # (rows, dim/4)
    c = torch.arange(cols, dtype=torch.float32)[:, None] * freq  # (cols, dim/4)
    row_pe = torch.cat([r.sin(), r.cos()], dim=-1)[:, None, :].expand(rows, cols, 2 * quarter)
    col_pe = torch.cat([c.sin(), c.cos()], dim=-1)[None, :, :].expand(rows, cols, 2 * quarter)
    return rearrange(torch.cat([row_pe, col_pe], dim=-1), "r c d -> (r c) d")


def block_sum(x: Tensor, p: int) -> Tensor:
    """x (N, C, H, W) -> (N, C, H/p, W/p), the sum of each p x p block as p * p strided adds, row by row
    (``avg_pool2d``'s summation order)."""
    terms = [x[..., i::p, j::p] for i in range(p) for j in range(p)]
    out = terms[0] + terms[1]
    for term in terms[2:]:
        out += term
    return out


def block_mean(x: Tensor, p: int) -> Tensor:
    """x (N, C, H, W) -> (N, C, H/p, W/p), the mean of each p x p block: ``avg_pool2d(x, p)`` bit for bit
    (the same summation order, then one division). On CPU ``avg_pool2d`` took 7.3 ms for a training
    batch of ego maps (32 x 4 x 128 x 128), this 1.4 ms."""
    return x if p == 1 else block_sum(x, p) / (p * p)


def pooled_ego_map(ego_map: Tensor, p: int) -> Tensor:
    """``block_mean(decode_ego_map(ego_map), p)`` to float32 rounding. Integer codes (a training batch)
    are block-summed as exact integers in float32 and divided once, instead of dividing every cell
    (12.9 -> 5.8 ms for a batch of 32 on one thread, 2026-12-20); floats (an env observation) as before."""
    if ego_map.is_floating_point() or p == 1:
        return block_mean(decode_ego_map(ego_map), p)
    return block_sum(ego_map.to(torch.float32), p) / float(EGO_LEVELS * p * p)


class MapEncoder(nn.Module):
    """Encodes egocentric maps. ego_map (N, C, S, S) float in [0, 1] or integer codes -> (N, E)."""

    def __init__(self, config: MapEncoderConfig) -> None:
        super().__init__()
        self.config = config
        # Learnable per-channel affine on the raw [0, 1] channels (cheap input scaling, 2C parameters).
        self.in_scale = nn.Parameter(torch.ones(config.in_channels, 1, 1))
        self.in_bias = nn.Parameter(torch.zeros(config.in_channels, 1, 1))
        chans = (config.in_channels, *config.stem_channels)
        n_stages = max(config.token_stages) + 1
        # One stem pass feeds every resolution (the reference runs its stem once per resolution).
        self.stages = nn.ModuleList([_ConvStage(chans[i], chans[i + 1]) for i in range(n_stages)])
        e = config.embed_dim
        self.patch_embed = nn.ModuleList()
        for stage, patch in zip(config.token_stages, config.patch_sizes, strict=True):
            self.patch_embed.append(nn.Linear(config.stem_channels[stage] * patch * patch, e))
            grid = config.stage_side(stage) // patch
            self.register_buffer(f"pos_{stage}", sinusoidal_positions_2d(grid, grid, e), persistent=False)
        self.level_embed = nn.Parameter(torch.zeros(len(config.token_stages), e))
        self.performer = Performer(config.performer)

    @property
    def n_tokens(self) -> int:
        cfg = self.config
        return sum(
            (cfg.stage_side(s) // p) ** 2 for s, p in zip(cfg.token_stages, cfg.patch_sizes, strict=True)
        )

    def stem(self, ego_map: Tensor) -> Tensor:
        """ego_map (N, C, S, S) -> the first stage's features (N, C_0, S/2p, S/2p):
        ``stages[0](avg_pool(decode(ego_map), p) * in_scale + in_bias)`` computed with less work (integer
        codes pooled before they are decoded, the affine folded into the first convolution); equal to
        that composition to float32 rounding (the reference: tests/policies/matt_diff/plain_kernels.py)."""
        x = pooled_ego_map(ego_map, self.config.input_pool)  # (N, C, S/p, S/p)
        first = self.stages[0]
        assert isinstance(first, _ConvStage)
        return first.forward_affine(x, self.in_scale, self.in_bias)

    def tokens(self, ego_map: Tensor) -> Tensor:
        """ego_map (N, C, S, S) -> tokens (N, n_tokens, E) (after the Performer)."""
        cfg = self.config
        expected = (cfg.in_channels, cfg.image_size, cfg.image_size)
        if ego_map.ndim != 4 or tuple(ego_map.shape[1:]) != expected:
            raise ValueError(
                f"MapEncoder expects ego_map of shape (N, *{expected}), got {tuple(ego_map.shape)}"
            )
        x = self.stem(ego_map)
        feats = [x]
        for conv_stage in self.stages[1:]:
            x = conv_stage(x)
            feats.append(x)
        token_sets = []
        for level, (stage, patch) in enumerate(zip(cfg.token_stages, cfg.patch_sizes, strict=True)):
            patches = rearrange(feats[stage], "n c (h p1) (w p2) -> n (h w) (c p1 p2)", p1=patch, p2=patch)
            pos: Tensor = getattr(self, f"pos_{stage}")
            token_sets.append(self.patch_embed[level](patches) + pos + self.level_embed[level])
        return self.performer(torch.cat(token_sets, dim=1))

    def forward(self, ego_map: Tensor) -> Tensor:
        return self.tokens(ego_map).mean(dim=1)
