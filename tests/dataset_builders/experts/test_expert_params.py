import math

import pytest

from lerobot_matt.dataset_builders.experts import (
    ExpertParams,
    FollowerParams,
    FrontierParams,
    GridParams,
    RrtParams,
    TimeParams,
    TrackParams,
    UncertaintyParams,
    make_expert,
)


@pytest.mark.parametrize(
    ("cls", "kwargs", "field"),
    [
        (GridParams, {"cell": 0}, "cell"),
        (GridParams, {"safety_margin": -1.0}, "safety_margin"),
        (GridParams, {"relaxed_margins": (9.0,)}, "relaxed_margins"),
        (RrtParams, {"max_iterations": 0}, "max_iterations"),
        (RrtParams, {"goal_bias": 1.5}, "goal_bias"),
        (RrtParams, {"cost_ratio": 0.5}, "cost_ratio"),
        (FollowerParams, {"max_step": math.nan}, "max_step"),
        (FollowerParams, {"min_speed": 20.0}, "min_speed"),
        (FrontierParams, {"reselect_every": 0}, "reselect_every"),
        (TrackParams, {"hold_radius_px": 10.0}, "hold_radius_px"),
        (UncertaintyParams, {"logdet_release": 20.0}, "logdet_release"),
        (TimeParams, {"track_steps": 0}, "track_steps"),
        (ExpertParams, {"grid": "x"}, "grid"),
    ],
)
def test_invalid_params_name_the_field(cls: type, kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        cls(**kwargs)


def test_defaults_are_valid_and_margin_is_8px() -> None:
    p = ExpertParams()
    assert p.grid.safety_margin == 8.0
    assert p.follower.max_step == 10.0


def test_make_expert_names() -> None:
    assert {make_expert(n).name for n in ("frontier", "uncertainty", "time")} == {
        "frontier",
        "uncertainty",
        "time",
    }
    with pytest.raises(ValueError, match="expert name"):
        make_expert("random")
