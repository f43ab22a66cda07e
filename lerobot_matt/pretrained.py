"""The trained model this repository ships: ``pretrained/matt_diff_cpu`` (cpu preset, procedural plans).

It lives in the source tree, not in the installed package (a wheel would carry 5 MB of weights for a
feature most users reach through the repository), so it is found relative to this file.
"""

from __future__ import annotations

from pathlib import Path

SHIPPED_MATT_DIFF = Path(__file__).resolve().parents[1] / "pretrained" / "matt_diff_cpu"


def shipped_matt_diff() -> Path:
    """The shipped checkpoint folder; a clear error when this is not a source checkout."""
    if not (SHIPPED_MATT_DIFF / "config.json").is_file():
        raise FileNotFoundError(
            f"the shipped model is not at {SHIPPED_MATT_DIFF}: it comes with a clone of the repository "
            "(pretrained/matt_diff_cpu), not with the installed package"
        )
    return SHIPPED_MATT_DIFF
