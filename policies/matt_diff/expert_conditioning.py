"""Expert conditioning (``--policy.expert_conditioning``): which expert's mode to sample.

Beyond the paper, whose policy chooses among the experts' modes by itself. Each training episode's task
is the name of the expert that drove it (the dataset's tasks, e.g. "frontier exploration"); a learned
embedding of it joins the U-Net's global conditioning. With probability ``expert_dropout`` a training
sample gets the null embedding instead, so the same model also samples unconditioned, as the paper's.

At inference the expert is ``inference_expert`` when it is set (a name of ``expert_names`` or a unique
prefix of one, e.g. "frontier"), else the observation's task when it is one of ``expert_names``, else
the null embedding (an env's own task description, as ``lerobot-eval`` passes it, names no expert).

Invariants: index ``len(expert_names)`` is the null embedding; in training every task must be one of
``expert_names`` (a task the model was not built with is an error naming it).

Shapes: B batch, X embedding width.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor, nn


def resolve_expert(name: str, names: Sequence[str]) -> int:
    """The index of ``name`` in ``names``: an exact name or a unique prefix; ValueError otherwise."""
    if name in names:
        return list(names).index(name)
    matches = [i for i, n in enumerate(names) if n.startswith(name)]
    if len(matches) != 1:
        raise ValueError(
            f"MattDiffConfig.inference_expert={name!r} must be one of {list(names)} or a unique prefix of one"
        )
    return matches[0]


class ExpertEmbedding(nn.Module):
    """index (B,) in [0, n_experts] (n_experts = the null embedding) -> (B, X)."""

    def __init__(self, n_experts: int, dim: int) -> None:
        super().__init__()
        self.n_experts = n_experts
        self.table = nn.Embedding(n_experts + 1, dim)

    def forward(self, index: Tensor) -> Tensor:
        return self.table(index)


def expert_index(
    tasks: Sequence[str] | None,
    names: Sequence[str],
    batch_size: int,
    device: torch.device,
    fixed: str | None = None,
    training: bool = False,
    dropout: float = 0.0,
) -> Tensor:
    """The expert index (B,) of each sample.

    tasks: the batch's ``task`` strings (None: the observation carries none). In training every task must
    be one of ``names``, and each sample is replaced by the null index with probability ``dropout``
    (torch's global generator, as every other dropout). At inference ``fixed`` wins, then a known task,
    then the null index."""
    null = len(names)
    position = {name: i for i, name in enumerate(names)}
    if training:
        if tasks is None or len(tasks) != batch_size:
            raise ValueError(f"expert_conditioning: a training batch needs {batch_size} 'task' strings")
        unknown = sorted({t for t in tasks if t not in position})
        if unknown:
            raise ValueError(f"expert_conditioning: tasks {unknown} are not among expert_names {list(names)}")
        index = torch.tensor([position[t] for t in tasks], device=device)
        drop = torch.rand(batch_size, device=device) < dropout
        return torch.where(drop, torch.full_like(index, null), index)
    if fixed is not None:
        return torch.full((batch_size,), resolve_expert(fixed, names), device=device)
    if tasks is None:
        return torch.full((batch_size,), null, device=device)
    if len(tasks) != batch_size:
        raise ValueError(f"expert_conditioning: {len(tasks)} 'task' strings for a batch of {batch_size}")
    return torch.tensor([position.get(t, null) for t in tasks], device=device)
