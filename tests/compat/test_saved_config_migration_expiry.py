"""Expiry of ``lerobot_matt/compat/saved_config_migration.py``: LeRobot's own loaders still refuse a MATT
config saved by an older version of the plugin (a removed field), so the migration hook is still needed."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from lerobot.configs.policies import PreTrainedConfig

from lerobot_matt.compat import saved_config_migration

SHIPPED_V1 = Path(__file__).resolve().parents[1] / "fixtures" / "shipped_config_v1"


@pytest.fixture
def unpatched() -> Iterator[None]:
    saved_config_migration.remove()
    try:
        yield
    finally:
        saved_config_migration.apply()


def test_lerobot_still_refuses_a_version_1_config(unpatched: None) -> None:
    assert not saved_config_migration.is_installed()
    try:
        PreTrainedConfig.from_pretrained(SHIPPED_V1)
    except Exception as exc:  # draccus's DecodingError today; any refusal keeps the hook needed
        assert "fast_kernels" in str(exc) or "safe_tie_break" in str(exc), exc
    else:
        pytest.fail(
            "upstream fixed it: LeRobot loads a MATT config saved before config_version without our hook: "
            "delete lerobot_matt/compat/saved_config_migration.py (and check that the migration still runs)"
        )


def test_the_hook_loads_it_and_is_restored() -> None:
    assert saved_config_migration.is_installed()
    config = PreTrainedConfig.from_pretrained(SHIPPED_V1)
    assert config.type == "matt_diff" and config.config_version == 2
