import math

import pytest
import torch

from lerobot_matt.policies.matt_diff.encoders import TargetEncoder, TargetEncoderConfig, target_slot_features
from lerobot_matt.policies.matt_diff.encoders.egocentric import rotation_world_to_agent


def encoder(**kw: object) -> TargetEncoder:
    args: dict = {"dim": 32, "n_heads": 2, "n_layers": 2, "ff_dim": 64, "dropout": 0.1}
    args.update(kw)
    torch.manual_seed(0)
    return TargetEncoder(TargetEncoderConfig(**args)).eval()


def inputs(seed: int = 0, n: int = 3, k: int = 6) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    gen = torch.Generator().manual_seed(seed)
    mu = torch.rand(n, k, 2, generator=gen) * 500
    a = torch.randn(n, k, 2, 2, generator=gen) * 8
    cov = a @ a.transpose(-1, -2) + 4 * torch.eye(2)
    targets = torch.cat([mu, cov[..., 0, 0:1], cov[..., 0, 1:2], cov[..., 1, 1:2]], dim=-1)
    mask = torch.tensor([[1, 0, 1, 1, 0, 0], [1, 1, 1, 1, 1, 1], [0, 0, 1, 0, 0, 0]], dtype=torch.float32)[:n]
    pose = torch.cat([torch.rand(n, 2, generator=gen) * 500, torch.rand(n, 1, generator=gen) * 6 - 3], -1)
    return targets, mask, pose


def test_shapes() -> None:
    t, m, p = inputs()
    assert encoder()(t, m, p).shape == (3, 32)


def test_permutation_invariant_over_slots() -> None:
    enc = encoder()
    t, m, p = inputs()
    perm = torch.randperm(6, generator=torch.Generator().manual_seed(3))
    torch.testing.assert_close(enc(t, m, p), enc(t[:, perm], m[:, perm], p), rtol=1e-5, atol=1e-5)


def test_undetected_slot_contents_are_ignored() -> None:
    enc = encoder()
    t, m, p = inputs()
    t2 = t.clone()
    t2[m == 0] = torch.randn(int((m == 0).sum()), 5) * 1e3
    torch.testing.assert_close(enc(t, m, p), enc(t2, m, p))


def test_all_masked_gives_the_learned_empty_vector() -> None:
    enc = encoder()
    t, _, p = inputs()
    out = enc(t, torch.zeros(3, 6), p)
    assert torch.isfinite(out).all()
    expected = enc.norm(enc.empty_set)
    torch.testing.assert_close(out, expected.expand(3, -1))
    # Gradient reaches the learned vector.
    enc.train()
    enc(t, torch.zeros(3, 6), p).sum().backward()
    assert enc.empty_set.grad is not None


def test_invariant_to_a_rigid_motion_of_world_and_agent() -> None:
    # Egocentric features: rotating/translating the whole scene leaves detected-slot features unchanged.
    t, m, p = inputs(n=2)
    m = torch.ones(2, 6)
    phi = torch.tensor(0.7)
    rot = rotation_world_to_agent(-phi)  # world rotation by +phi
    shift = torch.tensor([40.0, -25.0])
    mu = t[..., :2] @ rot.T + shift
    cov = torch.stack([t[..., 2], t[..., 3], t[..., 3], t[..., 4]], -1).reshape(2, 6, 2, 2)
    cov2 = rot @ cov @ rot.T
    t2 = torch.cat([mu, cov2[..., 0, 0:1], cov2[..., 0, 1:2], cov2[..., 1, 1:2]], dim=-1)
    p2 = torch.cat([p[:, :2] @ rot.T + shift, p[:, 2:] + phi], dim=-1)
    f1 = target_slot_features(t, m, p, 250.0, 256.0)
    f2 = target_slot_features(t2, m, p2, 250.0, 256.0)
    torch.testing.assert_close(f1, f2, rtol=1e-4, atol=1e-4)


def test_slot_features_follow_the_paper() -> None:
    targets = torch.tensor([[[110.0, 50.0, 4.0, 0.0, 9.0], [1.0, 2.0, 3.0, 0.0, 3.0]]])
    mask = torch.tensor([[1.0, 0.0]])
    pose = torch.tensor([[100.0, 50.0, math.pi / 2]])
    f = target_slot_features(targets, mask, pose, sigma_bar_px=250.0, position_scale_px=10.0)
    # Detected: q = (0, -1) after the scale; covariance rotated by 90 degrees swaps the variances.
    torch.testing.assert_close(f[0, 0, :2], torch.tensor([0.0, -1.0]), atol=1e-5, rtol=0)
    torch.testing.assert_close(f[0, 0, 2:5] * 250.0**2, torch.tensor([9.0, 0.0, 4.0]), atol=1e-3, rtol=1e-4)
    # Undetected: q(x, 0) and Sigma_bar (identity after scaling), log-det ratio exactly 1.
    torch.testing.assert_close(f[0, 1, :2], torch.tensor([-5.0, 10.0]), atol=1e-4, rtol=0)
    torch.testing.assert_close(f[0, 1, 2:], torch.tensor([1.0, 0.0, 1.0, 1.0]), atol=1e-5, rtol=0)


def test_sigma_bar_is_configurable() -> None:
    t, m, p = inputs()
    f = target_slot_features(t, torch.zeros_like(m), p, sigma_bar_px=100.0, position_scale_px=256.0)
    torch.testing.assert_close(f[..., 5], torch.ones(3, 6))


def test_bad_shapes_raise() -> None:
    t, m, p = inputs()
    with pytest.raises(ValueError, match="targets"):
        encoder()(t[..., :4], m, p)
    with pytest.raises(ValueError, match=r"mask \(N, K\)"):
        encoder()(t, m[:, :3], p)


@pytest.mark.parametrize(
    ("kwargs", "field"), [({"sigma_bar_px": 1.0}, "sigma_bar_px"), ({"dim": 30, "n_heads": 4}, "dim")]
)
def test_config_validation(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        TargetEncoderConfig(**kwargs)
