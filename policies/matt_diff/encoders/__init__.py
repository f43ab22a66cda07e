"""Observation encoders of MATT-Diff, importable on their own (the BC and DQN baselines reuse them).

``MapEncoder(MapEncoderConfig(...))``: ego_map (N, 4, S, S) in [0, 1] -> (N, E_map).
``TargetEncoder(TargetEncoderConfig(...))``: targets (N, K, 5) world frame, mask (N, K), pose (N, 3)
-> (N, E_target); permutation-invariant over the K slots.
``FrameEncoder(FrameEncoderConfig(...))``: both, fused into the per-step conditioning c_t (N, cond_dim).
``Performer(PerformerConfig(...))``: FAVOR+ transformer, x (N, L, D) -> (N, L, D).
"""

from lerobot_matt.policies.matt_diff.encoders.egocentric import (
    unpack_targets,
    world_to_agent_covariances,
    world_to_agent_points,
)
from lerobot_matt.policies.matt_diff.encoders.frame_encoder import FrameEncoder, FrameEncoderConfig
from lerobot_matt.policies.matt_diff.encoders.map_encoder import MapEncoder, MapEncoderConfig
from lerobot_matt.policies.matt_diff.encoders.performer import (
    FavorSelfAttention,
    Performer,
    PerformerConfig,
    favor_attention,
)
from lerobot_matt.policies.matt_diff.encoders.target_encoder import (
    SLOT_FEATURE_DIM,
    TargetEncoder,
    TargetEncoderConfig,
    target_slot_features,
)

__all__ = [
    "SLOT_FEATURE_DIM",
    "FavorSelfAttention",
    "FrameEncoder",
    "FrameEncoderConfig",
    "MapEncoder",
    "MapEncoderConfig",
    "Performer",
    "PerformerConfig",
    "TargetEncoder",
    "TargetEncoderConfig",
    "favor_attention",
    "target_slot_features",
    "unpack_targets",
    "world_to_agent_covariances",
    "world_to_agent_points",
]
