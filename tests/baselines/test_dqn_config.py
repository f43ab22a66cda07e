from collections.abc import Callable

import pytest

from lerobot_matt.baselines.dqn_config import DqnConfig


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("maps", ()),
        ("timesteps", 0),
        ("ego_pool", 0),
        ("buffer_size", -1),
        ("learning_starts", -1),
        ("env_preset", "fast"),
        ("collision_mode", "bounce"),
        ("net_arch", (32, 0)),
        ("target_dim", 18),
        ("learning_rate", 0.0),
        ("gamma", 1.5),
        ("exploration_final_eps", -0.1),
        ("collision_penalty", -1.0),
    ],
)
def test_bad_values_raise_naming_the_field(
    make_dqn_config: Callable[..., DqnConfig], field: str, value: object
) -> None:
    with pytest.raises(ValueError, match=f"DqnConfig.{field}"):
        make_dqn_config(**{field: value})


def test_dict_round_trip(make_dqn_config: Callable[..., DqnConfig]) -> None:
    cfg = make_dqn_config(maps=("procedural:1", "procedural:2"), net_arch=(8, 8))
    assert DqnConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ValueError, match="unknown fields"):
        DqnConfig.from_dict({**cfg.to_dict(), "epsilon": 0.1})
