"""``lerobot-matt diagnose``: a policy on a built dataset's episodes, open loop and closed loop, with the
action error binned by the distance to the nearest wall (see ``lerobot_matt.evaluation.diagnostics``)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any


def _indices(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        if "-" in part:
            lo, hi = part.split("-")
            out.extend(range(int(lo), int(hi) + 1))
        elif part:
            out.append(int(part))
    if not out or min(out) < 0:
        raise argparse.ArgumentTypeError(f"episodes must be indices like 0,1,5-9, got {text!r}")
    return out


def register(subparsers: argparse._SubParsersAction) -> None:
    from lerobot_matt.cli.config_defaults import add_field_option
    from lerobot_matt.dataset_builders.config import BuildConfig

    parser = subparsers.add_parser(
        "diagnose",
        help="policy vs expert labels on a dataset's episodes (open / closed loop, by wall distance)",
        description=__doc__,
    )
    parser.add_argument("--policy", required=True, type=Path, help="matt_diff / matt_bc checkpoint")
    parser.add_argument("--root", required=True, type=Path, help="dataset folder (build-dataset --root)")
    parser.add_argument("--episodes", required=True, type=_indices, help="episode indices, e.g. 0-2,7")
    add_field_option(
        parser,
        "--max-steps",
        BuildConfig,
        "closed-loop steps per episode, at most the recorded length (default %(default)s, as build-dataset)",
        type=int,
    )
    parser.add_argument(
        "--samples",
        type=int,
        default=1,
        help="open loop: also report the best of this many samples per window (default 1: off)",
    )
    parser.add_argument("--no-open-loop", action="store_true", help="skip the open-loop check")
    parser.add_argument("--no-closed-loop", action="store_true", help="skip the closed-loop replay")
    parser.add_argument(
        "--safe-sampling", action="store_true", help="closed loop with safe sampling (default: plain)"
    )
    parser.add_argument("--json", type=Path, default=None, help="also write the result here")
    parser.set_defaults(func=run)


def _print_bins(title: str, rows: list[dict[str, Any]]) -> None:
    print(f"{title}: L2 error of the first executed action vs the expert label (normalised units)")
    print(f"  {'wall dist [px]':<16}{'frames':>8}{'mean':>9}{'median':>9}")
    for r in rows:
        mean = "-" if r["mean_error"] is None else f"{r['mean_error']:.3f}"
        med = "-" if r["median_error"] is None else f"{r['median_error']:.3f}"
        print(f"  {r['bin_px']:<16}{r['frames']:>8}{mean:>9}{med:>9}")


def run(args: argparse.Namespace) -> int:
    from dataclasses import asdict

    import torch
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.utils.constants import OBS_STATE

    import lerobot_matt  # noqa: F401  (registers the policies)
    from lerobot_matt.evaluation.diagnostics import (
        StepRows,
        episode_arrays,
        episode_provenance,
        open_loop,
        replay_episode,
    )
    from lerobot_matt.evaluation.learned import LeRobotPolicyMethod, resolve_pretrained_dir

    torch.set_num_threads(1)
    try:
        provenance = episode_provenance(args.root)
    except FileNotFoundError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    bad = [e for e in args.episodes if e >= len(provenance)]
    if bad:
        print(f"error: episodes {bad} not in the dataset ({len(provenance)} episodes)", file=sys.stderr)
        return 2
    config = json.loads((resolve_pretrained_dir(args.policy) / "config.json").read_text())
    name = (
        "bc"
        if config["type"] == "matt_bc"
        else "matt_diff"
        if config.get("use_map_encoder", True)
        else "matt_diff_nomap"
    )
    overrides = {"safe_sampling": args.safe_sampling} if name != "bc" else {}
    method = LeRobotPolicyMethod(name, args.policy, "cpu", overrides=overrides)
    result: dict[str, Any] = {"policy": str(args.policy), "root": str(args.root), "episodes": args.episodes}
    dataset = LeRobotDataset(args.root.name, root=args.root)
    if not args.no_open_loop:
        raw = set(getattr(method.policy.config, "unnormalized_keys", ()))
        normalised = [k for k in method.policy.config.input_features if k not in raw]
        if normalised:
            print(
                f"error: open loop needs raw observation inputs; {normalised} are normalised", file=sys.stderr
            )
            return 2
        if args.samples < 1:
            print(f"error: --samples must be >= 1, got {args.samples}", file=sys.stderr)
            return 2
        rows = StepRows()
        best_rows = StepRows() if args.samples > 1 else None
        open_loop(method.policy, method.postprocessor, dataset, args.episodes, rows, args.samples, best_rows)
        result["open_loop"] = rows.binned()
        _print_bins("open loop", result["open_loop"])
        if best_rows is not None:
            result["open_loop_best_of_samples"] = {"samples": args.samples, "bins": best_rows.binned()}
            _print_bins(f"open loop, best of {args.samples} samples", best_rows.binned())
    if not args.no_closed_loop:
        rows = StepRows()
        replays = []
        for ep in args.episodes:
            expert_path = episode_arrays(dataset, ep)[OBS_STATE]  # the recorded expert trajectory
            replays.append(replay_episode(method, provenance[ep], expert_path, rows, args.max_steps))
            r = replays[-1]
            print(
                f"episode {r.episode}: {r.steps} steps, blocked {r.blocked_steps} (first at "
                f"{r.first_blocked_step}), frozen {r.frozen}, explored {r.explored_policy:.3f}, "
                f"mean gap to the expert path {r.mean_path_gap_px:.1f} px"
            )
        result["closed_loop"] = rows.binned()
        result["replays"] = [asdict(r) for r in replays]
        _print_bins("closed loop", result["closed_loop"])
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=1))
    return 0
