from collections.abc import Callable
from pathlib import Path

import torch
from lerobot.policies.factory import make_pre_post_processors
from lerobot.processor import NormalizerProcessorStep
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_matt.policies.matt_diff.configuration_matt_diff import MattDiffConfig
from lerobot_matt.policies.matt_diff.features import OBS_EGO_MAP, OBS_TARGET_MASK, OBS_TARGETS


def stats() -> dict[str, dict[str, torch.Tensor]]:
    return {
        OBS_STATE: {"min": torch.tensor([0.0, 0.0, -3.2]), "max": torch.tensor([500.0, 300.0, 3.2])},
        OBS_TARGETS: {"min": torch.zeros(5), "max": torch.full((5,), 1e4)},
        OBS_TARGET_MASK: {"min": torch.zeros(6), "max": torch.ones(6)},
        OBS_EGO_MAP: {"min": torch.zeros(128), "max": torch.ones(128)},
        ACTION: {"min": torch.tensor([-10.0, -10.0]), "max": torch.tensor([10.0, 10.0])},
    }


def normalizer(pre: object) -> NormalizerProcessorStep:
    return next(s for s in pre.steps if isinstance(s, NormalizerProcessorStep))  # type: ignore[attr-defined]


def test_inputs_raw_actions_identity(
    make_config: Callable[..., MattDiffConfig], make_frame: Callable
) -> None:
    # Actions are the env's [-1, 1] fractions of max_step: asymmetric dataset min/max must not shift them
    # (the agent-frame rotation is only exact on unshifted, isotropic values).
    cfg = make_config()
    pre, post = make_pre_post_processors(cfg, dataset_stats=stats())
    frame = make_frame(batch=2)
    batch = {**frame, ACTION: torch.tensor([[0.9, -1.0], [0.0, 0.5]])}
    out = pre(batch)
    for key in (OBS_STATE, OBS_TARGETS, OBS_TARGET_MASK, OBS_EGO_MAP):
        torch.testing.assert_close(out[key], frame[key], rtol=0, atol=0)
    torch.testing.assert_close(out[ACTION], batch[ACTION], rtol=0, atol=0)
    torch.testing.assert_close(post(out[ACTION]), batch[ACTION], rtol=0, atol=0)


def test_normalised_keys_follow_config(make_config: Callable[..., MattDiffConfig]) -> None:
    cfg = make_config(unnormalized_keys=(OBS_TARGET_MASK, OBS_EGO_MAP))
    pre, _ = make_pre_post_processors(cfg, dataset_stats=stats())
    assert normalizer(pre).normalize_observation_keys == {OBS_STATE, OBS_TARGETS}


def test_processors_reload_with_checkpoint(
    make_config: Callable[..., MattDiffConfig], make_frame: Callable, tmp_path: Path
) -> None:
    cfg = make_config()
    pre, post = make_pre_post_processors(cfg, dataset_stats=stats())
    pre.save_pretrained(tmp_path)
    post.save_pretrained(tmp_path)
    pre2, post2 = make_pre_post_processors(cfg, pretrained_path=str(tmp_path))
    assert set(normalizer(pre2).normalize_observation_keys or ()) == set()
    frame = {**make_frame(batch=1), ACTION: torch.tensor([[3.0, -4.0]])}
    a, b = pre(dict(frame)), pre2(dict(frame))
    for key in a:
        if isinstance(a[key], torch.Tensor):
            torch.testing.assert_close(a[key], b[key], rtol=0, atol=0)
    torch.testing.assert_close(post2(a[ACTION]), post(a[ACTION]))
