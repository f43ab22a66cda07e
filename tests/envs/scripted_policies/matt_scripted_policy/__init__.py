"""A scripted LeRobot policy for the ``lerobot-eval`` success tests (test helper, not shipped).

``--policy.discover_packages_path=matt_scripted_policy --policy.type=matt_scripted`` with this folder's
parent on PYTHONPATH. ``--policy.behaviour``:

* ``circle``: tiny circles (1 px per step, the heading turning 0.5 rad per step), so the 1 rad field
  of view sweeps every direction within 13 steps without the agent leaving its spawn neighbourhood;
  in a small open room every target is detected and nothing is hit: a sure success.
* ``wall``: full speed along +x until the wall; under the paper preset (collision terminates) a sure
  failure.

Config, policy and processor factory live in one module: LeRobot's factory looks the policy class and
``make_matt_scripted_pre_post_processors`` up in the config's module when its name has no
``configuration_``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import torch
from lerobot.configs.policies import PreTrainedConfig
from lerobot.optim.optimizers import AdamConfig
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.processor.factory import make_policy_processor_pipelines
from lerobot.utils.constants import OBS_STATE

BEHAVIOURS = ("circle", "wall")
_TURN_RAD = 0.5
_CIRCLE_SPEED = 0.1  # fraction of the env's max_step (10 px): 1 px per step


@PreTrainedConfig.register_subclass("matt_scripted")
@dataclass
class MattScriptedConfig(PreTrainedConfig):
    behaviour: str = "circle"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.behaviour not in BEHAVIOURS:
            raise ValueError(
                f"MattScriptedConfig.behaviour must be one of {BEHAVIOURS}, got {self.behaviour!r}"
            )

    @property
    def observation_delta_indices(self) -> None:
        return None

    @property
    def action_delta_indices(self) -> None:
        return None

    @property
    def reward_delta_indices(self) -> None:
        return None

    def get_optimizer_preset(self) -> AdamConfig:
        return AdamConfig()

    def get_scheduler_preset(self) -> None:
        return None

    def validate_features(self) -> None:
        if OBS_STATE not in (self.input_features or {}):
            raise ValueError(f"MattScriptedConfig needs the input feature {OBS_STATE!r}")


class MattScriptedPolicy(PreTrainedPolicy):
    config_class = MattScriptedConfig
    name = "matt_scripted"

    def __init__(self, config: MattScriptedConfig, **kwargs: Any) -> None:
        super().__init__(config)
        self.config: MattScriptedConfig = config
        self._t = 0

    def get_optim_params(self) -> dict:
        return {}

    def reset(self) -> None:
        self._t = 0

    def forward(self, batch: dict[str, torch.Tensor]) -> tuple[torch.Tensor, dict | None]:
        raise NotImplementedError("matt_scripted is not trainable")

    def predict_action_chunk(self, batch: dict[str, torch.Tensor], **kwargs: Any) -> torch.Tensor:
        return self.select_action(batch)[:, None]

    def select_action(self, batch: dict[str, torch.Tensor], **kwargs: Any) -> torch.Tensor:
        n = batch[OBS_STATE].shape[0]
        if self.config.behaviour == "wall":
            action = torch.tensor([1.0, 0.0])
        else:
            angle = _TURN_RAD * self._t
            action = _CIRCLE_SPEED * torch.tensor([math.cos(angle), math.sin(angle)])
        self._t += 1
        return action.expand(n, 2).clone()


def make_matt_scripted_pre_post_processors(config: MattScriptedConfig, dataset_stats: Any = None) -> Any:
    return make_policy_processor_pipelines(input_steps=[], output_steps=[])
