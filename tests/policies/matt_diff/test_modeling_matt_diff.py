from collections.abc import Callable
from pathlib import Path

import pytest
import torch
from lerobot.policies.factory import get_policy_class
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_matt.policies.matt_diff.configuration_matt_diff import MattDiffConfig
from lerobot_matt.policies.matt_diff.features import OBS_EGO_MAP, OBS_TARGET_MASK, OBS_TARGETS
from lerobot_matt.policies.matt_diff.modeling_matt_diff import MattDiffPolicy
from lerobot_matt.policies.matt_diff.presets import policy_kwargs

from .plain_kernels import OPEN_LOOP_ATOL, use_plain_kernels

Frame = Callable[..., dict[str, torch.Tensor]]


def build(cfg: MattDiffConfig, seed: int = 0) -> MattDiffPolicy:
    torch.manual_seed(seed)
    return MattDiffPolicy(cfg).eval()


def test_factory_finds_policy_by_convention() -> None:
    assert get_policy_class("matt_diff") is MattDiffPolicy


def test_training_forward_and_backward(
    make_config: Callable[..., MattDiffConfig], make_window: Callable
) -> None:
    cfg = make_config(n_obs_steps=3, horizon=16, n_action_steps=4)
    policy = build(cfg).train()
    loss, out = policy.forward(make_window(cfg, batch=3))
    assert out is None and loss.ndim == 0 and torch.isfinite(loss)
    loss.backward()
    enc = policy.diffusion.frame_encoder
    assert enc.map_encoder is not None
    for module in (enc.map_encoder, enc.target_encoder, policy.diffusion.unet):
        assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in module.parameters())


def test_fast_and_plain_kernels_give_the_same_open_loop_outputs_loss_and_gradients(
    make_config: Callable[..., MattDiffConfig], make_window: Callable, make_frame: Frame
) -> None:
    # The reference: the same weights with torch's Mish and the stem computed the long way.
    fast = build(make_config(), seed=5)
    plain = use_plain_kernels(build(make_config(), seed=5))
    assert not any(isinstance(m, torch.nn.Mish) for m in fast.modules())
    assert any(isinstance(m, torch.nn.Mish) for m in plain.modules())
    # 48 windows: the U-Net's activations are above the size from which the exp-based Mish runs.
    window = make_window(plain.config, batch=48, seed=2)
    frame = make_frame(batch=48, seed=3)
    noise = torch.randn(48, plain.config.horizon, 2, generator=torch.Generator().manual_seed(4))
    torch.testing.assert_close(
        fast.predict_action_chunk(window, noise=noise),
        plain.predict_action_chunk(window, noise=noise),
        rtol=0,
        atol=OPEN_LOOP_ATOL,
    )
    torch.testing.assert_close(
        fast.select_action(frame, noise=noise),
        plain.select_action(frame, noise=noise),
        rtol=0,
        atol=OPEN_LOOP_ATOL,
    )
    losses = []
    for policy in (plain.train(), fast.train()):
        torch.manual_seed(0)  # the same training noise and timesteps
        loss, _ = policy.forward(window)
        loss.backward()
        losses.append(loss)
    torch.testing.assert_close(losses[1], losses[0], rtol=1e-5, atol=1e-6)
    for (name, p_plain), p_fast in zip(plain.named_parameters(), fast.parameters(), strict=True):
        if p_plain.grad is not None:
            torch.testing.assert_close(p_fast.grad, p_plain.grad, rtol=1e-3, atol=1e-5, msg=name)


def test_global_conditioning_shape(make_config: Callable[..., MattDiffConfig], make_window: Callable) -> None:
    cfg = make_config(n_obs_steps=3)
    policy = build(cfg)
    window = make_window(cfg, batch=2)
    assert policy.diffusion.encode_observations(window).shape == (2, 3, cfg.cond_dim)
    # T_o embeddings, the 2 earlier poses in the current agent frame (3 numbers each), the clearance scan.
    scan = cfg.clearance_sectors
    assert policy.diffusion._prepare_global_conditioning(window).shape == (2, 3 * cfg.cond_dim + 6 + scan)
    no_motion = build(make_config(n_obs_steps=3, motion_input=False))
    assert no_motion.diffusion._prepare_global_conditioning(window).shape == (2, 3 * cfg.cond_dim + scan)


def test_predict_action_chunk_directly(
    make_config: Callable[..., MattDiffConfig], make_window: Callable, make_frame: Frame
) -> None:
    cfg = make_config(n_obs_steps=2, horizon=16, n_action_steps=5)
    policy = build(cfg)
    chunk = policy.predict_action_chunk(make_window(cfg, batch=3))
    assert chunk.shape == (3, 5, 2) and torch.isfinite(chunk).all()
    # A single frame is treated like an episode start (repeated T_o times); queues are untouched.
    frame = make_frame(batch=2)
    torch.manual_seed(1)
    single = policy.predict_action_chunk(frame)
    window = {k: v.unsqueeze(1).repeat(1, 2, *[1] * (v.ndim - 1)) for k, v in frame.items()}
    torch.manual_seed(1)
    repeated = policy.predict_action_chunk(window)
    torch.testing.assert_close(single, repeated)
    assert all(len(q) == 0 for q in policy._queues.values())


def _rotate_scene(frame: dict[str, torch.Tensor], phi: float) -> dict[str, torch.Tensor]:
    """Rotate world, agent and beliefs by phi about the world origin (the ego map does not change)."""
    c, s = torch.cos(torch.tensor(phi)), torch.sin(torch.tensor(phi))
    rot = torch.stack([torch.stack([c, -s]), torch.stack([s, c])])  # world-frame rotation
    out = dict(frame)
    state = frame[OBS_STATE].clone()
    state[..., :2] = state[..., :2] @ rot.T
    state[..., 2] = state[..., 2] + phi
    out[OBS_STATE] = state
    t = frame[OBS_TARGETS].clone()
    t[..., :2] = t[..., :2] @ rot.T
    cov = torch.stack([torch.stack([t[..., 2], t[..., 3]], -1), torch.stack([t[..., 3], t[..., 4]], -1)], -2)
    cov = rot @ cov @ rot.T
    t[..., 2], t[..., 3], t[..., 4] = cov[..., 0, 0], cov[..., 0, 1], cov[..., 1, 1]
    out[OBS_TARGETS] = t
    return out


def test_egocentric_actions_rotate_with_the_scene(
    make_config: Callable[..., MattDiffConfig], make_frame: Frame
) -> None:
    # Detected slots only: undetected ones sit at the world origin, which the rotation moves too.
    cfg = make_config(n_obs_steps=1, horizon=8, n_action_steps=4, down_dims=(16, 32))
    policy = build(cfg)
    frame = make_frame(batch=2, seed=3)
    frame[OBS_TARGET_MASK] = torch.ones_like(frame[OBS_TARGET_MASK])
    noise = torch.randn(2, cfg.horizon, 2, generator=torch.Generator().manual_seed(0))
    phi = 0.7
    base = policy.predict_action_chunk(frame, noise=noise)
    turned = policy.predict_action_chunk(_rotate_scene(frame, phi), noise=noise)
    c, s = torch.cos(torch.tensor(phi)), torch.sin(torch.tensor(phi))
    rot = torch.stack([torch.stack([c, -s]), torch.stack([s, c])])
    torch.testing.assert_close(turned, base @ rot.T, atol=1e-4, rtol=1e-4)
    # With world-frame actions (the reference's choice) the same scene gives unrotated actions.
    world = build(
        make_config(
            n_obs_steps=1,
            horizon=8,
            n_action_steps=4,
            down_dims=(16, 32),
            egocentric_actions=False,
            clip_sample_range=1.0,
        )
    )
    torch.testing.assert_close(
        world.predict_action_chunk(_rotate_scene(frame, phi), noise=noise),
        world.predict_action_chunk(frame, noise=noise),
        atol=1e-4,
        rtol=1e-4,
    )


def test_select_action_matches_predict_action_chunk(
    make_config: Callable[..., MattDiffConfig], make_frame: Frame
) -> None:
    cfg = make_config(n_obs_steps=2, n_action_steps=4)
    policy = build(cfg)
    frame = make_frame(batch=2)
    torch.manual_seed(5)
    chunk = policy.predict_action_chunk(frame)
    torch.manual_seed(5)
    first = [policy.select_action(frame) for _ in range(4)]
    torch.testing.assert_close(torch.stack(first, dim=1), chunk)


def test_each_frame_is_encoded_once(make_config: Callable[..., MattDiffConfig], make_frame: Frame) -> None:
    cfg = make_config(n_obs_steps=3, n_action_steps=4)
    policy = build(cfg)
    encoded: list[int] = []
    mapped: list[int] = []
    enc = policy.diffusion.frame_encoder
    enc.target_encoder.register_forward_hook(lambda m, args, out: encoded.append(out.shape[0]))
    assert enc.map_encoder is not None
    enc.map_encoder.register_forward_hook(lambda m, args, out: mapped.append(out.shape[0]))
    chunks: list[int] = []
    unet_forward = policy.diffusion.generate_actions_from_embeddings

    def counting(
        cond: torch.Tensor,
        poses: torch.Tensor,
        ego_map: torch.Tensor | None = None,
        noise: torch.Tensor | None = None,
    ) -> torch.Tensor:
        chunks.append(cond.shape[1])
        return unet_forward(cond, poses, ego_map, noise=noise)

    policy.diffusion.generate_actions_from_embeddings = counting  # type: ignore[method-assign]
    for step in range(10):
        action = policy.select_action(make_frame(batch=2, seed=step))
        assert action.shape == (2, 2)
    # 10 steps -> 10 single-frame encodings of the batch (never the 3-frame window again), 3 chunks.
    assert encoded == [2] * 10
    assert mapped == [2] * 10
    assert chunks == [3, 3, 3]
    assert len(policy._queues["observation.matt_diff_map"]) == 3
    assert len(policy._queues["observation.matt_diff_target"]) == 3
    policy.reset()
    assert all(len(q) == 0 for q in policy._queues.values())


@pytest.mark.parametrize("map_obs_steps", [None, 1, 2])
def test_cached_embeddings_equal_fresh_encoding(
    make_config: Callable[..., MattDiffConfig], make_frame: Frame, map_obs_steps: int | None
) -> None:
    # The per-frame cache of select_action gives the same window embeddings as encoding the window,
    # also when only the latest map_obs_steps ego maps count.
    cfg = make_config(n_obs_steps=3, n_action_steps=2, map_obs_steps=map_obs_steps)
    policy = build(cfg)
    with torch.no_grad():
        policy.diffusion.frame_encoder.map_absent.normal_()  # a non-zero absent-map embedding
    frames = [make_frame(batch=1, seed=s) for s in range(4)]
    for f in frames:
        policy.select_action(f)
    maps = torch.stack(list(policy._queues["observation.matt_diff_map"]), dim=1)
    targets = torch.stack(list(policy._queues["observation.matt_diff_target"]), dim=1)
    cached = policy.diffusion.fuse_window(maps, targets)
    window = {k: torch.stack([f[k] for f in frames[1:]], dim=1) for k in frames[0]}
    fresh = policy.diffusion.encode_observations(window)
    torch.testing.assert_close(cached, fresh)
    # The oldest frame's map matters exactly when it is encoded.
    window[OBS_EGO_MAP] = window[OBS_EGO_MAP].clone()
    window[OBS_EGO_MAP][:, 0] = 1.0 - window[OBS_EGO_MAP][:, 0]
    changed = policy.diffusion.encode_observations(window)
    assert torch.equal(changed[:, 0], fresh[:, 0]) == (map_obs_steps is not None)


def test_ablation_without_map(
    make_policy_features: Callable[..., dict],
    make_config: Callable[..., MattDiffConfig],
    make_window: Callable,
    make_frame: Frame,
) -> None:
    cfg = make_config(
        input_features=make_policy_features(drop=(OBS_EGO_MAP,)), use_map_encoder=False, clearance_input=False
    )
    policy = build(cfg)
    assert policy.diffusion.frame_encoder.map_encoder is None
    assert not any("map_encoder" in k for k in policy.state_dict())
    window = make_window(cfg)
    window.pop(OBS_EGO_MAP)
    loss, _ = policy.train().forward(window)
    assert torch.isfinite(loss)
    frame = make_frame()
    frame.pop(OBS_EGO_MAP)
    assert policy.eval().select_action(frame).shape == (2, 2)


def test_map_changes_the_actions(make_config: Callable[..., MattDiffConfig], make_frame: Frame) -> None:
    policy = build(make_config())
    frame = make_frame(batch=1)
    other = dict(frame)
    other[OBS_EGO_MAP] = torch.zeros_like(frame[OBS_EGO_MAP])
    noise = torch.randn(1, 16, 2)
    assert not torch.allclose(
        policy.predict_action_chunk(frame, noise), policy.predict_action_chunk(other, noise)
    )


def test_clearance_input_widens_the_conditioning_and_reads_the_current_map(
    make_config: Callable[..., MattDiffConfig], make_window: Callable, make_frame: Frame
) -> None:
    cfg = make_config(n_obs_steps=2, clearance_input=True)
    policy = build(cfg)
    window = make_window(cfg, batch=2)
    cond = policy.diffusion._prepare_global_conditioning(window)
    assert cond.shape == (2, 2 * cfg.cond_dim + 3 + cfg.clearance_sectors)
    # Only the current frame's map enters the scan: blanking the older one leaves the scan unchanged.
    older = {**window, OBS_EGO_MAP: window[OBS_EGO_MAP].clone()}
    older[OBS_EGO_MAP][:, 0] = 0.0
    scan = slice(-cfg.clearance_sectors, None)
    torch.testing.assert_close(policy.diffusion._prepare_global_conditioning(older)[:, scan], cond[:, scan])
    # select_action (cached embeddings) and predict_action_chunk agree, as without the scan.
    frame = make_frame(batch=2)
    torch.manual_seed(5)
    chunk = policy.predict_action_chunk(frame)
    torch.manual_seed(5)
    first = [policy.select_action(frame) for _ in range(cfg.n_action_steps)]
    torch.testing.assert_close(torch.stack(first, dim=1), chunk)
    loss, _ = policy.train().forward(window)
    assert torch.isfinite(loss)
    with pytest.raises(ValueError, match="clearance_input"):
        policy.diffusion.global_conditioning(
            policy.diffusion.encode_observations(window), window[OBS_STATE], None
        )
    with pytest.raises(ValueError, match="clearance_input"):
        make_config(clearance_input=True, use_map_encoder=False)
    with pytest.raises(ValueError, match="clearance_sectors"):
        make_config(clearance_sectors=0)


def test_sample_temperature_scales_the_initial_noise(
    make_config: Callable[..., MattDiffConfig], make_frame: Frame
) -> None:
    frame = make_frame(batch=2)
    cold = build(make_config(sample_temperature=0.3))
    torch.manual_seed(3)
    drawn = cold.predict_action_chunk(frame)
    torch.manual_seed(3)
    noise = 0.3 * torch.randn(2, cold.config.horizon, 2)  # the same numbers, scaled
    torch.testing.assert_close(drawn, cold.predict_action_chunk(frame, noise))
    # Temperature 0 with DDIM: one deterministic chunk per observation, whatever the torch seed.
    frozen = build(make_config(sample_temperature=0.0, noise_scheduler_type="DDIM"))
    torch.manual_seed(1)
    first = frozen.predict_action_chunk(frame)
    torch.manual_seed(2)
    torch.testing.assert_close(frozen.predict_action_chunk(frame), first)
    # Temperature 1 leaves LeRobot's own draw unchanged.
    plain = build(make_config(sample_temperature=1.0))
    torch.manual_seed(3)
    default = plain.predict_action_chunk(frame)
    torch.manual_seed(3)
    torch.testing.assert_close(default, plain.predict_action_chunk(frame, torch.randn(2, 16, 2)))
    with pytest.raises(ValueError, match="sample_temperature"):
        make_config(sample_temperature=-0.1)


def test_safe_candidates_have_their_own_temperature(
    make_config: Callable[..., MattDiffConfig], make_frame: Frame
) -> None:
    frame = make_frame(batch=2)
    frame[OBS_EGO_MAP] = torch.ones_like(frame[OBS_EGO_MAP])  # all free: no fallback, the draws decide

    def first_action(seed: int, **fields: object) -> torch.Tensor:
        policy = build(make_config(safe_sampling=True, noise_scheduler_type="DDIM", **fields), seed=4)
        torch.manual_seed(seed)
        return policy.select_action(frame)

    # Candidates at temperature 1 whatever the plain temperature: the same draws as a T = 1 policy.
    torch.testing.assert_close(
        first_action(7, sample_temperature=0.15, safe_sample_temperature=1.0),
        first_action(7, sample_temperature=1.0),
    )
    # Candidates at temperature 0 (DDIM): every draw is the same chunk.
    cold = {"sample_temperature": 0.0, "safe_sample_temperature": 0.0}
    torch.testing.assert_close(first_action(1, **cold), first_action(2, **cold))
    spread = {"sample_temperature": 0.0, "safe_sample_temperature": 1.0}
    assert not torch.allclose(first_action(1, **spread), first_action(2, **spread))
    with pytest.raises(ValueError, match="safe_sample_temperature"):
        make_config(safe_sample_temperature=-1.0)


def test_bad_batch_names_key_and_shape(
    make_config: Callable[..., MattDiffConfig], make_frame: Frame, make_window: Callable
) -> None:
    cfg = make_config()
    policy = build(cfg)
    frame = make_frame()
    frame.pop(OBS_TARGET_MASK)
    with pytest.raises(ValueError, match=r"missing 'observation.target_mask' \(expected shape \(B, K\)\)"):
        policy.select_action(frame)
    window = make_window(cfg)
    window[OBS_EGO_MAP] = window[OBS_EGO_MAP][..., :64, :64]
    with pytest.raises(
        ValueError, match=r"'observation.ego_map' has shape .* expected \(B, T_o=2, 4, 128, 128\)"
    ):
        policy.forward(window)


def test_save_load_round_trip(
    make_config: Callable[..., MattDiffConfig], make_frame: Frame, tmp_path: Path
) -> None:
    cfg = make_config()
    policy = build(cfg, seed=3)
    frame = make_frame(batch=2)
    torch.manual_seed(11)
    before = torch.stack([policy.select_action(frame) for _ in range(cfg.n_action_steps + 1)])
    policy.save_pretrained(tmp_path / "ckpt")
    loaded = MattDiffPolicy.from_pretrained(tmp_path / "ckpt")
    assert loaded.config.cond_dim == cfg.cond_dim and not loaded.training
    for key, value in policy.state_dict().items():
        torch.testing.assert_close(loaded.state_dict()[key], value, rtol=0, atol=0)
    torch.manual_seed(11)
    after = torch.stack([loaded.select_action(frame) for _ in range(cfg.n_action_steps + 1)])
    torch.testing.assert_close(after, before, rtol=0, atol=0)


def test_paper_preset_has_about_83m_parameters(make_config: Callable[..., MattDiffConfig]) -> None:
    cfg = make_config(tiny=False, **{**policy_kwargs("paper"), "device": "cpu"})
    with torch.device("meta"):
        policy = MattDiffPolicy(cfg)
    n = sum(p.numel() for p in policy.parameters())
    # The authors' network has ~82.9 M parameters.
    assert 80e6 < n < 86e6, n
    assert policy.config.n_obs_steps == 6 and policy.diffusion.unet is not None
    assert OBS_STATE in cfg.input_features and ACTION in cfg.output_features
