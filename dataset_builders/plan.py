"""The episode plan: which expert, map and seeds each episode index gets, derived from the config only.

Every seed comes from ``np.random.SeedSequence(config.seed, spawn_key=(index, stream))``, so episode ``i``
is the same whatever the number of workers, and a resume or a rebuild regenerates it bit for bit.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from lerobot_matt.dataset_builders.config import PROCEDURAL, BuildConfig
from lerobot_matt.dataset_builders.features import EXPERT_TASKS
from lerobot_matt.dataset_builders.shard import plan_indices

_EPISODE_STREAM = 0
_MAP_STREAM = 1


@dataclass(frozen=True)
class EpisodeSpec:
    """One planned episode.

    Attributes:
        index: episode index in the dataset.
        expert: expert name; ``task`` is its behaviour string.
        map_spec: a map spec of ``config.maps`` (``procedural``, another family, ``FAMILY:SEED`` or a
            map file path).
        map_seed: the plan seed of a ``procedural`` episode (the rollout loads ``procedural:map_seed``),
            else None; other bare families draw their plan from the episode seed inside the env.
        episode_seed: seed of ``env.reset`` and of the expert.
        max_steps: episode length limit.
    """

    index: int
    expert: str
    task: str
    map_spec: str
    map_seed: int | None
    episode_seed: int
    max_steps: int

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _derive(seed: int, index: int, stream: int) -> int:
    words = np.random.SeedSequence(seed, spawn_key=(index, stream)).generate_state(2, dtype=np.uint32)
    return (int(words[0]) << 31) ^ int(words[1])  # 63 bits: fits every seed argument we pass it to


def make_plan(config: BuildConfig) -> list[EpisodeSpec]:
    """Episode ``i`` uses expert ``i mod E`` and map ``(i div E) mod M`` (balanced, deterministic).

    With ``config.shard`` only that shard's indices are planned; each keeps its plan index ``i``, hence
    the same expert, map and seeds as in the unsharded build.
    """
    n_experts = len(config.experts)
    plan = []
    for i in plan_indices(config.episodes, config.shard):
        expert = config.experts[i % n_experts]
        map_spec = config.maps[(i // n_experts) % len(config.maps)]
        plan.append(
            EpisodeSpec(
                index=i,
                expert=expert,
                task=EXPERT_TASKS[expert],
                map_spec=map_spec,
                map_seed=_derive(config.seed, i, _MAP_STREAM) if map_spec == PROCEDURAL else None,
                episode_seed=_derive(config.seed, i, _EPISODE_STREAM),
                max_steps=config.max_steps,
            )
        )
    return plan
