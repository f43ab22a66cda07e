from collections.abc import Callable
from pathlib import Path

import pytest
import torch
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_matt.policies.matt_bc.configuration_matt_bc import MattBcConfig
from lerobot_matt.policies.matt_bc.modeling_matt_bc import MattBcPolicy
from lerobot_matt.policies.matt_diff.features import OBS_EGO_MAP, OBS_TARGET_MASK, OBS_TARGETS

Make = Callable[..., MattBcConfig]
Frame = Callable[..., dict[str, torch.Tensor]]


def build(cfg: MattBcConfig, seed: int = 0) -> MattBcPolicy:
    torch.manual_seed(seed)
    return MattBcPolicy(cfg).eval()


def test_forward_shapes_and_gradients(make_config: Make, make_window: Callable) -> None:
    cfg = make_config(n_obs_steps=3, horizon=6, n_action_steps=2)
    policy = build(cfg).train()
    batch = make_window(cfg, batch=4)
    loss, info = policy.forward(batch)
    assert loss.ndim == 0 and torch.isfinite(loss) and info["mse"] == pytest.approx(float(loss.detach()))
    loss.backward()
    enc = policy.frame_encoder
    assert enc.map_encoder is not None
    for module in (enc.map_encoder, enc.target_encoder, policy.head):
        assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in module.parameters())
    per_sample, _ = policy.forward(batch, reduction="none")
    assert per_sample.shape == (4,)
    torch.testing.assert_close(per_sample.mean(), loss)


def test_loss_ignores_padded_actions(make_config: Make, make_window: Callable) -> None:
    cfg = make_config(horizon=4, n_action_steps=2)
    policy = build(cfg)
    batch = make_window(cfg, batch=2)
    batch["action_is_pad"][:, 2:] = True
    base, _ = policy.forward(batch)
    batch[ACTION][:, 2:] = 1e3  # garbage where padded
    changed, _ = policy.forward(batch)
    torch.testing.assert_close(base, changed)


def test_bad_batches_are_named(make_config: Make, make_window: Callable) -> None:
    cfg = make_config(horizon=4, n_action_steps=2)
    policy = build(cfg)
    batch = make_window(cfg)
    with pytest.raises(ValueError, match=OBS_TARGET_MASK):
        policy.forward({k: v for k, v in batch.items() if k != OBS_TARGET_MASK})
    with pytest.raises(ValueError, match=ACTION):
        policy.forward({**batch, ACTION: batch[ACTION][:, :3]})
    with pytest.raises(ValueError, match=OBS_EGO_MAP):
        policy.predict_action_chunk({**batch, OBS_EGO_MAP: batch[OBS_EGO_MAP][..., :64, :64]})


def test_loss_decreases_on_a_tiny_batch(make_config: Make, make_window: Callable) -> None:
    cfg = make_config(horizon=4, n_action_steps=2)
    policy = build(cfg).train()
    batch = make_window(cfg, batch=4, seed=3)
    opt = torch.optim.Adam(policy.parameters(), lr=3e-3)
    losses = []
    for _ in range(30):
        loss, _ = policy.forward(batch)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    assert losses[-1] < 0.3 * losses[0], losses


def test_predict_action_chunk_alone(make_config: Make, make_window: Callable, make_frame: Frame) -> None:
    cfg = make_config(n_obs_steps=2, horizon=6, n_action_steps=3)
    policy = build(cfg)
    chunk = policy.predict_action_chunk(make_window(cfg, batch=3))
    assert chunk.shape == (3, 3, 2) and torch.isfinite(chunk).all()
    # A single frame is an episode start (the frame repeated T_o times); the queues are untouched.
    frame = make_frame(batch=2)
    single = policy.predict_action_chunk(frame)
    window = {k: v.unsqueeze(1).repeat(1, 2, *[1] * (v.ndim - 1)) for k, v in frame.items()}
    torch.testing.assert_close(single, policy.predict_action_chunk(window))
    assert all(len(q) == 0 for q in policy._queues.values())


def test_select_action_uses_history_and_chunks(make_config: Make, make_frame: Frame) -> None:
    cfg = make_config(n_obs_steps=2, horizon=6, n_action_steps=3)
    policy = build(cfg)
    frames = [make_frame(batch=2, seed=s) for s in range(7)]
    calls = 0
    original = policy._head

    def counting(window: torch.Tensor) -> torch.Tensor:
        nonlocal calls
        calls += 1
        return original(window)

    policy._head = counting  # type: ignore[method-assign]
    actions = [policy.select_action(f) for f in frames]
    assert calls == 3 and all(a.shape == (2, 2) for a in actions)  # chunks at steps 0, 3, 6
    # The chunk predicted at step 3 is the one of the window (frame 2, frame 3).
    window = {k: torch.stack([frames[2][k], frames[3][k]], dim=1) for k in frames[0]}
    expected = original(policy._encode_window(window))[:, :3]
    torch.testing.assert_close(torch.stack(actions[3:6], dim=1), expected)
    policy.reset()
    torch.testing.assert_close(policy.select_action(frames[0]), actions[0])


def test_integer_ego_map_codes_equal_float_maps(make_config: Make, make_frame: Frame) -> None:
    policy = build(make_config())
    frame = make_frame(batch=2)
    codes = {**frame, OBS_EGO_MAP: (frame[OBS_EGO_MAP] * 255).round().to(torch.int64)}
    torch.testing.assert_close(policy.predict_action_chunk(codes), policy.predict_action_chunk(frame))


def test_without_map_encoder(make_config: Make, make_frame: Frame) -> None:
    cfg = make_config(use_map_encoder=False)
    cfg.input_features = {k: v for k, v in cfg.input_features.items() if k != OBS_EGO_MAP}
    policy = build(cfg)
    assert policy.frame_encoder.map_encoder is None
    frame = {k: v for k, v in make_frame().items() if k != OBS_EGO_MAP}
    assert policy.select_action(frame).shape == (2, 2)


def test_save_load_round_trip_gives_identical_actions(
    make_config: Make, make_frame: Frame, tmp_path: Path
) -> None:
    from lerobot.policies.factory import get_policy_class

    cfg = make_config()
    policy = build(cfg, seed=5)
    policy.save_pretrained(tmp_path / "bc")
    loaded = get_policy_class("matt_bc").from_pretrained(tmp_path / "bc")
    assert isinstance(loaded, MattBcPolicy) and not loaded.training
    for k, v in policy.state_dict().items():
        assert torch.equal(v, loaded.state_dict()[k]), k
    frames = [make_frame(batch=2, seed=s) for s in range(6)]
    policy.reset()
    for f in frames:
        torch.testing.assert_close(policy.select_action(f), loaded.select_action(f), rtol=0, atol=0)
    assert isinstance(loaded.config, MattBcConfig) and loaded.config.horizon == cfg.horizon
    assert loaded.config.input_features[OBS_TARGETS].shape == (6, 5)
    assert OBS_STATE in loaded.config.unnormalized_keys


@pytest.mark.parametrize("heading_input", [False, True])
def test_heading_input(make_config: Make, make_frame: Frame, heading_input: bool) -> None:
    policy = build(make_config(heading_input=heading_input))
    frame = {**make_frame(batch=2), OBS_TARGET_MASK: torch.zeros(2, 6)}  # nothing detected
    turned = {**frame, OBS_STATE: frame[OBS_STATE] + torch.tensor([0.0, 0.0, 1.0])}
    same = torch.allclose(policy.predict_action_chunk(frame), policy.predict_action_chunk(turned))
    # Without the flag the heading is invisible when no target is detected (the paper's inputs).
    assert same is not heading_input
