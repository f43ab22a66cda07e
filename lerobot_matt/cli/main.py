"""Entry point of the ``lerobot-matt`` console script.

Subcommands live in their own modules; each exposes ``register(subparsers)`` which adds its parser
and sets ``func`` (a callable taking the parsed ``argparse.Namespace`` and returning an exit code).
``perf`` groups the benchmarks: each ``lerobot_matt.cli.perf_<name>`` module registers under it.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

# (module, kind): kind "top" registers on the root parser, "perf" under `lerobot-matt perf`.
_SUBCOMMANDS: tuple[tuple[str, str], ...] = (
    ("lerobot_matt.cli.build_dataset", "top"),
    ("lerobot_matt.cli.merge_datasets", "top"),
    ("lerobot_matt.cli.merge_results", "top"),
    ("lerobot_matt.cli.evaluate", "top"),
    ("lerobot_matt.cli.train_dqn", "top"),
    ("lerobot_matt.cli.diagnose", "top"),
    ("lerobot_matt.cli.val_loss", "top"),
    ("lerobot_matt.cli.floorplans", "top"),
    ("lerobot_matt.cli.edit_dataset", "top"),
    ("lerobot_matt.cli.view", "top"),
    ("lerobot_matt.cli.info", "top"),
    ("lerobot_matt.cli.info_gap", "top"),
    ("lerobot_matt.cli.plot_explored", "top"),
    ("lerobot_matt.cli.perf_env", "perf"),
    ("lerobot_matt.cli.perf_experts", "perf"),
    ("lerobot_matt.cli.perf_build", "perf"),
    ("lerobot_matt.cli.perf_loader", "perf"),
    ("lerobot_matt.cli.perf_policy", "perf"),
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="lerobot-matt", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    perf = sub.add_parser("perf", help="benchmarks (print JSON with --json)")
    perf_sub = perf.add_subparsers(dest="perf_command", required=True)
    for module_name, kind in _SUBCOMMANDS:
        module = importlib.import_module(module_name)  # every subcommand ships: a missing one is an error
        module.register(sub if kind == "top" else perf_sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
