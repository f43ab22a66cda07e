"""The ``--map`` / ``--maps`` argument of every CLI: one grammar (``envs.world.map_spec``), checked at parse
time so that a malformed spec is a usage error naming the spec and the grammar."""

from __future__ import annotations

import argparse

from lerobot_matt.envs.world.map_spec import GRAMMAR, parse_map_spec

MAP_HELP = f"map spec: {GRAMMAR}"


def map_spec_arg(text: str) -> str:
    """argparse ``type=`` of a map spec (returns the spec unchanged)."""
    try:
        parse_map_spec(text, check_file=False)  # the commands themselves report a missing file
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text
