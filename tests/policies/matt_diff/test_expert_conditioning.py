"""Expert conditioning: the expert's embedding reaches the U-Net, training reads the batch's tasks (with
dropout to the null embedding), inference takes ``inference_expert``, then a known task, then null."""

from __future__ import annotations

from collections.abc import Callable
from types import SimpleNamespace

import pandas as pd
import pytest
import torch

from lerobot_matt.policies.matt_diff.configuration_matt_diff import MattDiffConfig
from lerobot_matt.policies.matt_diff.expert_conditioning import expert_index, resolve_expert
from lerobot_matt.policies.matt_diff.modeling_matt_diff import MattDiffPolicy

NAMES = ("frontier exploration", "uncertainty-based hybrid", "time-based hybrid")
Frame = Callable[..., dict[str, torch.Tensor]]


def conditioned(make_config: Callable[..., MattDiffConfig], **fields: object) -> MattDiffPolicy:
    torch.manual_seed(0)
    cfg = make_config(expert_conditioning=True, expert_names=NAMES, **fields)
    policy = MattDiffPolicy(cfg).eval()
    assert policy.diffusion.expert_embedding is not None
    torch.nn.init.normal_(policy.diffusion.expert_embedding.table.weight, std=3.0)  # distinct embeddings
    return policy


def test_resolve_expert_by_name_or_unique_prefix() -> None:
    assert resolve_expert("time-based hybrid", NAMES) == 2
    assert resolve_expert("frontier", NAMES) == 0
    with pytest.raises(ValueError, match=r"inference_expert='hybrid'.*must be one of"):
        resolve_expert("hybrid", NAMES)


def test_training_index_reads_tasks_and_drops_to_null() -> None:
    tasks = [NAMES[2], NAMES[0], NAMES[1], NAMES[0]]
    index = expert_index(tasks, NAMES, 4, torch.device("cpu"), training=True, dropout=0.0)
    assert index.tolist() == [2, 0, 1, 0]
    torch.manual_seed(0)
    dropped = expert_index(tasks * 250, NAMES, 1000, torch.device("cpu"), training=True, dropout=0.3)
    share = float((dropped == len(NAMES)).float().mean())
    assert 0.25 < share < 0.35
    with pytest.raises(ValueError, match=r"tasks \['walk'\] are not among expert_names"):
        expert_index(["walk"], NAMES, 1, torch.device("cpu"), training=True)
    with pytest.raises(ValueError, match="needs 2 'task' strings"):
        expert_index(None, NAMES, 2, torch.device("cpu"), training=True)


def test_inference_index_fixed_then_task_then_null() -> None:
    cpu = torch.device("cpu")
    env_task = "Explore the floor plan ..."  # what lerobot-eval passes: the env's own description
    assert expert_index([env_task, NAMES[1]], NAMES, 2, cpu).tolist() == [3, 1]
    assert expert_index([env_task, NAMES[1]], NAMES, 2, cpu, fixed="frontier").tolist() == [0, 0]
    assert expert_index(None, NAMES, 2, cpu).tolist() == [3, 3]
    # Dropout is for training only.
    assert expert_index([NAMES[1]] * 50, NAMES, 50, cpu, dropout=0.9).tolist() == [1] * 50


def test_the_expert_changes_the_actions(
    make_config: Callable[..., MattDiffConfig], make_frame: Frame
) -> None:
    policy = conditioned(make_config)
    frame = make_frame(batch=1)
    noise = torch.randn(1, 16, 2)
    chunks = [
        policy.predict_action_chunk({**frame, "task": [task]}, noise) for task in (*NAMES, "the env's task")
    ]
    for i in range(len(chunks)):
        for j in range(i + 1, len(chunks)):
            assert not torch.allclose(chunks[i], chunks[j]), (i, j)
    # An unknown task and no task at all are the same null embedding.
    torch.testing.assert_close(chunks[3], policy.predict_action_chunk(frame, noise))
    # inference_expert overrides the observation's task.
    policy.config.inference_expert = "time"
    torch.testing.assert_close(policy.predict_action_chunk({**frame, "task": [NAMES[0]]}, noise), chunks[2])


def test_select_action_uses_the_expert(make_config: Callable[..., MattDiffConfig], make_frame: Frame) -> None:
    policy = conditioned(make_config, safe_sampling=False)
    frame = make_frame(batch=1)
    actions = []
    for task in NAMES[:2]:
        policy.reset()
        torch.manual_seed(3)
        actions.append(policy.select_action({**frame, "task": [task]}))
    assert not torch.allclose(actions[0], actions[1])


def test_training_reaches_the_embedding(
    make_config: Callable[..., MattDiffConfig], make_window: Callable
) -> None:
    policy = conditioned(make_config, expert_dropout=0.0).train()
    window = make_window(policy.config, batch=3)
    loss, _ = policy.forward({**window, "task": [NAMES[0], NAMES[2], NAMES[0]]})
    loss.backward()
    assert policy.diffusion.expert_embedding is not None
    grad = policy.diffusion.expert_embedding.table.weight.grad
    assert grad is not None
    assert grad[0].abs().sum() > 0 and grad[2].abs().sum() > 0
    assert grad[1].abs().sum() == 0 and grad[3].abs().sum() == 0  # neither seen nor dropped


def test_names_come_from_the_dataset_tasks(make_config: Callable[..., MattDiffConfig]) -> None:
    meta = SimpleNamespace(tasks=pd.DataFrame({"task_index": [0, 1, 2]}, index=list(NAMES)), root=None)
    policy = MattDiffPolicy(make_config(expert_conditioning=True), dataset_meta=meta)
    assert policy.config.expert_names == NAMES
    assert policy.config.global_cond_dim == make_config().global_cond_dim + policy.config.expert_embed_dim


def test_off_by_default_and_fails_loudly(make_config: Callable[..., MattDiffConfig]) -> None:
    plain = MattDiffPolicy(make_config())
    assert plain.diffusion.expert_embedding is None
    assert not any("expert" in k for k in plain.state_dict())
    with pytest.raises(ValueError, match="expert_conditioning needs expert_names"):
        MattDiffPolicy(make_config(expert_conditioning=True))
    with pytest.raises(ValueError, match="inference_expert='walk'"):
        make_config(expert_conditioning=True, expert_names=NAMES, inference_expert="walk")
    with pytest.raises(ValueError, match="expert_dropout"):
        make_config(expert_dropout=1.0)
    with pytest.raises(ValueError, match="must be distinct"):
        make_config(expert_names=(NAMES[0], NAMES[0]))


def test_save_load_round_trip(
    make_config: Callable[..., MattDiffConfig], make_frame: Frame, tmp_path
) -> None:
    policy = conditioned(make_config)
    policy.save_pretrained(tmp_path)
    loaded = MattDiffPolicy.from_pretrained(tmp_path).eval()
    assert loaded.config.expert_names == NAMES
    frame = {**make_frame(batch=1), "task": [NAMES[1]]}
    noise = torch.randn(1, 16, 2)
    torch.testing.assert_close(
        loaded.predict_action_chunk(frame, noise), policy.predict_action_chunk(frame, noise)
    )
