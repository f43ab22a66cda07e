"""``make_config``: a tiny MattDiffConfig (the shared factories are in tests/policies/conftest.py)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest

from lerobot_matt.policies.matt_diff.configuration_matt_diff import MattDiffConfig

from ..conftest import tiny_config


@pytest.fixture
def make_config() -> Callable[..., MattDiffConfig]:
    def _make(tiny: bool = True, **overrides: Any) -> MattDiffConfig:
        return tiny_config("matt_diff", tiny=tiny, **overrides)

    return _make
