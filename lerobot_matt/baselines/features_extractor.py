"""stable-baselines3 features extractor of the DQN baseline: compact ego-map CNN + matt_diff target encoder.

Map: a small strided CNN instead of the matt_diff Performer map encoder. DQN evaluates its network on
every env step and on 2 x batch observations per gradient step; even the cpu-preset Performer encoder
takes ~0.6 s per batch-32 gradient step on one thread (forward + backward 420 ms, target forward 164 ms),
against ~30 ms for this CNN, which would bring training to a few env steps per second. A flattened CNN
also keeps the wall layout spatially explicit for the Q-values. The reference DQN also used a small CNN
(Conv k4 s3 / k3 s2 over the 128 x 128 map).
Targets: the matt_diff ``TargetEncoder`` itself (agent-frame slot features, masked set attention, mean
pooling), smaller; the reference DQN fed the raw global pose and slots instead.
Heading: (cos theta, sin theta) go to the Q-head directly. The 16 actions are world-frame displacements
while the map and the target features are agent-frame, so without the heading the network cannot tell
which action drives into the wall it sees (a first 40k-step run without it hit a wall within ~20 steps
in every evaluation episode). Absolute x, y are left out: they do not transfer between maps.
"""

from __future__ import annotations

import torch
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import Tensor, nn

from lerobot_matt.policies.matt_diff.encoders.target_encoder import TargetEncoder, TargetEncoderConfig

HEADING_FEATURES = 2  # cos theta, sin theta


class TrackingFeaturesExtractor(BaseFeaturesExtractor):
    """Features of the DQN Q-network over the :mod:`~lerobot_matt.baselines.dqn_observation` space."""

    def __init__(
        self,
        observation_space: spaces.Dict,
        map_embed_dim: int = 256,
        target_encoder: TargetEncoderConfig | None = None,
    ) -> None:
        if map_embed_dim < 1:
            raise ValueError(f"map_embed_dim must be >= 1, got {map_embed_dim}")
        target_cfg = target_encoder or TargetEncoderConfig(dim=128, n_layers=1, ff_dim=256, dropout=0.0)
        super().__init__(observation_space, features_dim=map_embed_dim + target_cfg.dim + HEADING_FEATURES)
        ego_space = observation_space.spaces["ego_map"]
        assert ego_space.shape is not None
        channels = ego_space.shape[0]
        # A stride-4 patchify conv first (NatureCNN-like): at 4 px per pooled cell each output sees 16 px of
        # world. Measured on one CPU thread, batch 64, 64 x 64 input: forward + backward ~28 ms, against
        # ~200 ms for a stride-2 5x5 first layer, which made gradient steps 95 % of the training time.
        self.cnn = nn.Sequential(
            nn.Conv2d(channels, 16, kernel_size=4, stride=4),
            nn.ReLU(),
            nn.Conv2d(16, 32, kernel_size=3, stride=2, padding=1),
            nn.ReLU(),
            nn.Conv2d(32, 64, kernel_size=3, stride=2, padding=1),
            nn.ReLU(),
            nn.Flatten(),
        )
        with torch.no_grad():
            n_flat = self.cnn(torch.zeros(1, *ego_space.shape)).shape[1]
        self.map_head = nn.Sequential(nn.Linear(n_flat, map_embed_dim), nn.ReLU())
        self.target_encoder = TargetEncoder(target_cfg)

    def forward(self, observations: dict[str, Tensor]) -> Tensor:
        # SB3's preprocess_obs already scaled the uint8 ego map to [0, 1].
        z_map = self.map_head(self.cnn(observations["ego_map"]))
        z_targets = self.target_encoder(
            observations["targets"], observations["target_mask"], observations["agent_pos"]
        )
        theta = observations["agent_pos"][:, 2:3]
        return torch.cat([z_map, z_targets, torch.cos(theta), torch.sin(theta)], dim=-1)
