import numpy as np
import torch
from gymnasium import spaces

from lerobot_matt.baselines.features_extractor import TrackingFeaturesExtractor
from lerobot_matt.policies.matt_diff.encoders import TargetEncoderConfig

K = 6


def _space() -> spaces.Dict:
    return spaces.Dict(
        {
            "agent_pos": spaces.Box(-np.inf, np.inf, (3,), np.float32),
            "targets": spaces.Box(-np.inf, np.inf, (K, 5), np.float32),
            "target_mask": spaces.Box(-np.inf, np.inf, (K,), np.float32),
            "ego_map": spaces.Box(0, 255, (4, 64, 64), np.uint8),
        }
    )


def _batch(seed: int, b: int = 3) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    var = 4 + torch.rand(b, K, 2, generator=g) * 100
    targets = torch.cat(
        [torch.rand(b, K, 2, generator=g) * 300, var[..., :1], torch.zeros(b, K, 1), var[..., 1:]], -1
    )
    return {
        "agent_pos": torch.cat([torch.rand(b, 2, generator=g) * 300, torch.rand(b, 1, generator=g)], -1),
        "targets": targets,
        "target_mask": torch.tensor([[1, 1, 0, 1, 0, 0]] * b, dtype=torch.float32),
        "ego_map": torch.rand(b, 4, 64, 64, generator=g),
    }


def _extractor() -> TrackingFeaturesExtractor:
    torch.manual_seed(0)
    cfg = TargetEncoderConfig(dim=16, n_heads=4, n_layers=1, ff_dim=32, dropout=0.0)
    return TrackingFeaturesExtractor(_space(), map_embed_dim=32, target_encoder=cfg).eval()


def test_output_shape_and_width() -> None:
    ext = _extractor()
    assert ext.features_dim == 32 + 16 + 2
    out = ext(_batch(0))
    assert out.shape == (3, 50) and torch.isfinite(out).all()


def test_heading_reaches_the_features() -> None:
    # World-frame actions need the heading: the same egocentric inputs at another theta must differ.
    ext = _extractor()
    batch = {**_batch(2), "target_mask": torch.zeros(3, K)}  # nothing detected: no pose via the targets
    turned = {**batch, "agent_pos": batch["agent_pos"] + torch.tensor([0.0, 0.0, 1.0])}
    a, b = ext(batch), ext(turned)
    torch.testing.assert_close(a[:, :-2], b[:, :-2])
    torch.testing.assert_close(
        b[:, -2:],
        torch.cat([torch.cos(turned["agent_pos"][:, 2:]), torch.sin(turned["agent_pos"][:, 2:])], -1),
    )
    assert not torch.allclose(a, b)


def test_slot_order_and_masked_slots_do_not_matter() -> None:
    ext = _extractor()
    batch = _batch(1)
    ref = ext(batch)
    perm = torch.tensor([3, 0, 5, 1, 4, 2])
    permuted = {**batch, "targets": batch["targets"][:, perm], "target_mask": batch["target_mask"][:, perm]}
    torch.testing.assert_close(ext(permuted), ref, atol=1e-5, rtol=1e-5)
    changed = batch["targets"].clone()
    changed[:, 2] = 12345.0  # slot 2 is masked out
    torch.testing.assert_close(ext({**batch, "targets": changed}), ref)
    moved = batch["targets"].clone()
    moved[:, 0, :2] += 50.0  # a detected slot moves: the features must change
    assert not torch.allclose(ext({**batch, "targets": moved}), ref)
