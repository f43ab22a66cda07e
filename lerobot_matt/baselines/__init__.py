"""Baselines of the paper's comparison that are not LeRobot policies: the DQN (stable-baselines3).

The BC baseline is the LeRobot policy plugin ``lerobot_matt.policies.matt_bc`` (``--policy.type=matt_bc``).
Training needs the ``dqn`` extra (stable-baselines3); it is imported only when a model is built or loaded.
"""

from lerobot_matt.baselines.discrete_actions import (
    ACTION_TABLE,
    DiscreteActionWrapper,
    discrete_to_env_action,
    discrete_to_px,
)
from lerobot_matt.baselines.dqn_checkpoint import DqnPolicy, load_dqn_policy, read_checkpoint
from lerobot_matt.baselines.dqn_config import DqnConfig
from lerobot_matt.baselines.dqn_observation import DqnObservationWrapper, dqn_observation

__all__ = [
    "ACTION_TABLE",
    "DiscreteActionWrapper",
    "DqnConfig",
    "DqnObservationWrapper",
    "DqnPolicy",
    "discrete_to_env_action",
    "discrete_to_px",
    "dqn_observation",
    "load_dqn_policy",
    "read_checkpoint",
]
