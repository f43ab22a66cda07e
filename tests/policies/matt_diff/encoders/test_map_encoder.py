import pytest
import torch

from lerobot_matt.dataset_builders.features import decode_ego_map
from lerobot_matt.policies.matt_diff.encoders import MapEncoder, MapEncoderConfig, PerformerConfig
from lerobot_matt.policies.matt_diff.encoders.map_encoder import block_mean, pooled_ego_map

from ..plain_kernels import plain_stem, use_plain_kernels


def small_config(**kw: object) -> MapEncoderConfig:
    args: dict = {
        "stem_channels": (8, 8, 8),
        "performer": PerformerConfig(dim=16, n_heads=2, n_layers=1, n_features=8),
    }
    args.update(kw)
    return MapEncoderConfig(**args)


def test_shapes_and_multi_resolution_tokens() -> None:
    enc = MapEncoder(small_config())
    x = torch.rand(3, 4, 128, 128)
    # 32x32 features / patch 4 -> 64 tokens, 16x16 / patch 2 -> 64 tokens.
    assert enc.n_tokens == 128
    assert enc.tokens(x).shape == (3, 128, 16)
    assert enc(x).shape == (3, 16)


def test_output_depends_on_the_map() -> None:
    enc = MapEncoder(small_config()).eval()
    x = torch.rand(2, 4, 128, 128)
    y = x.clone()
    y[:, :, :64] = 0
    assert not torch.allclose(enc(x), enc(y))


def test_other_image_size() -> None:
    enc = MapEncoder(small_config(image_size=64))
    assert enc(torch.rand(1, 4, 64, 64)).shape == (1, 16)


def test_wrong_shape_names_expected_shape() -> None:
    enc = MapEncoder(small_config())
    with pytest.raises(ValueError, match=r"\(4, 128, 128\)"):
        enc(torch.rand(1, 3, 128, 128))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"token_stages": (1, 3)}, "token_stages"),
        ({"patch_sizes": (3, 2)}, "patch_sizes"),
        ({"token_stages": (1,), "patch_sizes": (4, 2)}, "token_stages"),
        ({"stem_channels": ()}, "stem_channels"),
    ],
)
def test_config_validation(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        small_config(**kwargs)


def test_paper_size_matches_reference_parameter_count() -> None:
    # The authors' map encoder has 5.70 M parameters.
    n = sum(p.numel() for p in MapEncoder(MapEncoderConfig()).parameters())
    assert abs(n - 5.70e6) / 5.70e6 < 0.02


def test_integer_codes_equal_float_map() -> None:
    # The dataset stores the ego map as uint8 codes k = 255 * value; LeRobot loads them as int64.
    enc = MapEncoder(small_config()).eval()
    codes = torch.randint(0, 256, (2, 4, 128, 128))
    torch.testing.assert_close(enc(codes), enc(codes.float() / 255.0), rtol=0, atol=0)


@pytest.mark.parametrize("p", [1, 2, 4])
def test_block_mean_is_avg_pool2d_bit_for_bit(p: int) -> None:
    gen = torch.Generator().manual_seed(p)
    x = torch.rand(3, 4, 32, 32, generator=gen)
    x[:, 2] = torch.randint(0, 256, (3, 32, 32), generator=gen).float() / 255  # the visit channel's levels
    assert torch.equal(block_mean(x, p), torch.nn.functional.avg_pool2d(x, p))


@pytest.mark.parametrize("p", [1, 2, 4])
def test_pooled_ego_map_equals_block_mean_of_the_decoded_map(p: int) -> None:
    codes = torch.randint(0, 256, (3, 4, 32, 32), generator=torch.Generator().manual_seed(p))
    expected = block_mean(decode_ego_map(codes), p)
    torch.testing.assert_close(pooled_ego_map(codes, p), expected, rtol=0, atol=2e-7)
    floats = decode_ego_map(codes)
    assert torch.equal(pooled_ego_map(floats, p), expected)  # an env observation: the plain path


@pytest.mark.parametrize("input_pool", [1, 2])
def test_the_fast_stem_computes_the_plain_function_and_gradients(input_pool: int) -> None:
    torch.manual_seed(input_pool)
    fast = MapEncoder(small_config(input_pool=input_pool))
    with torch.no_grad():  # a trained, non-trivial input affine (the fold is exact only if done right)
        fast.in_scale.copy_(torch.rand(4, 1, 1) + 0.5)
        fast.in_bias.copy_(torch.randn(4, 1, 1))
    plain = MapEncoder(small_config(input_pool=input_pool))
    plain.load_state_dict(fast.state_dict())  # the same parameters, the same keys
    use_plain_kernels(plain)
    for ego_map in (torch.randint(0, 256, (3, 4, 128, 128)), torch.rand(3, 4, 128, 128)):
        torch.testing.assert_close(fast.stem(ego_map), plain_stem(fast, ego_map), rtol=1e-5, atol=1e-5)
        out_plain, out_fast = plain(ego_map), fast(ego_map)
        torch.testing.assert_close(out_fast, out_plain, rtol=1e-5, atol=1e-5)
        plain.zero_grad()
        fast.zero_grad()
        weights = torch.randn_like(out_plain)
        (out_plain * weights).sum().backward()
        (out_fast * weights).sum().backward()
        for (name, p_plain), p_fast in zip(plain.named_parameters(), fast.parameters(), strict=True):
            assert p_plain.grad is not None and p_fast.grad is not None, name
            # float32 sums over 3 x 128 x 128 pixels: errors scale with the gradient's size (~1e-5 of
            # max |grad| measured), a wrong fold with the gradient itself.
            scale = float(p_plain.grad.abs().max())
            torch.testing.assert_close(p_fast.grad, p_plain.grad, rtol=0, atol=1e-4 * scale, msg=name)
