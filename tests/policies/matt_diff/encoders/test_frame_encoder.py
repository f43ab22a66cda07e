import pytest
import torch

from lerobot_matt.policies.matt_diff.encoders import (
    FrameEncoder,
    FrameEncoderConfig,
    MapEncoderConfig,
    PerformerConfig,
    TargetEncoderConfig,
)


def config(use_map: bool) -> FrameEncoderConfig:
    map_cfg = MapEncoderConfig(
        stem_channels=(8, 8, 8), performer=PerformerConfig(dim=16, n_heads=2, n_layers=1, n_features=8)
    )
    return FrameEncoderConfig(
        map_encoder=map_cfg if use_map else None,
        target_encoder=TargetEncoderConfig(dim=16, n_heads=2, n_layers=1, ff_dim=32),
        cond_dim=24,
    )


def frame(n: int = 2) -> tuple[torch.Tensor, ...]:
    return torch.rand(n, 4, 128, 128), torch.rand(n, 6, 5) * 50 + 1, torch.ones(n, 6), torch.rand(n, 3)


def test_fused_shape_with_and_without_map() -> None:
    ego, t, m, p = frame()
    with_map = FrameEncoder(config(True))
    assert with_map.uses_map and with_map(ego, t, m, p).shape == (2, 24)
    no_map = FrameEncoder(config(False))
    assert not no_map.uses_map and no_map.map_encoder is None
    assert no_map(None, t, m, p).shape == (2, 24)
    n_with = sum(x.numel() for x in with_map.parameters())
    assert sum(x.numel() for x in no_map.parameters()) < n_with


def test_missing_map_raises() -> None:
    _, t, m, p = frame()
    with pytest.raises(ValueError, match="ego_map"):
        FrameEncoder(config(True))(None, t, m, p)
