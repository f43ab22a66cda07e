from collections.abc import Callable
from pathlib import Path

import pytest
import torch
from lerobot.policies.factory import make_pre_post_processors
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_matt.policies.matt_bc.configuration_matt_bc import MattBcConfig
from lerobot_matt.policies.matt_bc.processor_matt_bc import make_matt_bc_pre_post_processors
from lerobot_matt.policies.matt_diff.features import OBS_EGO_MAP, OBS_TARGET_MASK, OBS_TARGETS

Make = Callable[..., MattBcConfig]
Frame = Callable[..., dict[str, torch.Tensor]]


def _stats() -> dict[str, dict[str, torch.Tensor]]:
    return {
        ACTION: {"min": torch.tensor([-10.0, -10.0]), "max": torch.tensor([10.0, 10.0])},
        OBS_STATE: {"min": torch.zeros(3), "max": torch.tensor([500.0, 500.0, 3.2])},
        OBS_TARGET_MASK: {"min": torch.zeros(6), "max": torch.ones(6)},
    }


def test_only_actions_are_normalised(make_config: Make, make_frame: Frame) -> None:
    cfg = make_config()
    pre, post = make_matt_bc_pre_post_processors(cfg, dataset_stats=_stats())
    frame = make_frame(batch=2)
    out = pre({**frame, ACTION: torch.tensor([[5.0, -10.0], [0.0, 10.0]])})
    for key in (OBS_STATE, OBS_TARGETS, OBS_TARGET_MASK, OBS_EGO_MAP):
        torch.testing.assert_close(out[key], frame[key])  # pose/beliefs stay in px, mask and map untouched
    torch.testing.assert_close(out[ACTION], torch.tensor([[0.5, -1.0], [0.0, 1.0]]))
    torch.testing.assert_close(post(torch.tensor([[0.5, -1.0]])), torch.tensor([[5.0, -10.0]]))


def test_missing_action_stats_are_named(make_config: Make) -> None:
    stats = _stats()
    del stats[ACTION]["max"]
    with pytest.raises(ValueError, match=r"'action'.*\['max'\]"):
        make_matt_bc_pre_post_processors(make_config(), dataset_stats=stats)


def test_processors_round_trip_through_a_checkpoint(
    make_config: Make, make_frame: Frame, tmp_path: Path
) -> None:
    cfg = make_config()
    pre, post = make_pre_post_processors(cfg, dataset_stats=_stats())  # found through the factory
    pre.save_pretrained(tmp_path)
    post.save_pretrained(tmp_path)
    pre2, post2 = make_pre_post_processors(cfg, pretrained_path=str(tmp_path))
    frame = {**make_frame(batch=1), ACTION: torch.tensor([[3.0, 4.0]])}
    a, b = pre(dict(frame)), pre2(dict(frame))
    for key in frame:
        torch.testing.assert_close(a[key], b[key])
    torch.testing.assert_close(post2(torch.tensor([[1.0, -1.0]])), torch.tensor([[10.0, -10.0]]))
