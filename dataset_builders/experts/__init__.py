"""The three expert planners of MATT-Diff: frontier exploration, uncertainty-based and time-based hybrids.

Usage::

    expert = make_expert("time")
    expert.reset(env.unwrapped.occupancy, env.unwrapped.params, np.random.default_rng(seed))
    action = expert.act(ExpertView.from_world_state(env.unwrapped.world_state))
    expert.mode  # "explore" or "track"
"""

from .base import EXPLORE, TRACK, Expert
from .expert_view import ExpertView
from .factory import EXPERTS, make_expert
from .params import (
    ExpertParams,
    FollowerParams,
    FrontierParams,
    GridParams,
    NavigatorParams,
    RrtParams,
    TimeParams,
    TrackParams,
    UncertaintyParams,
)

__all__ = [
    "EXPERTS",
    "EXPLORE",
    "TRACK",
    "Expert",
    "ExpertParams",
    "ExpertView",
    "FollowerParams",
    "FrontierParams",
    "GridParams",
    "NavigatorParams",
    "RrtParams",
    "TimeParams",
    "TrackParams",
    "UncertaintyParams",
    "make_expert",
]
