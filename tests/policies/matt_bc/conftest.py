"""``make_config``: a tiny MattBcConfig (the shared factories are in tests/policies/conftest.py)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest

from lerobot_matt.policies.matt_bc.configuration_matt_bc import MattBcConfig

from ..conftest import tiny_config


@pytest.fixture
def make_config() -> Callable[..., MattBcConfig]:
    def _make(tiny: bool = True, **overrides: Any) -> MattBcConfig:
        return tiny_config("matt_bc", tiny=tiny, **overrides)

    return _make
