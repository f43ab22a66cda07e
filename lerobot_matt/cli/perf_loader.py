"""``lerobot-matt perf loader``: ms per training sample (6 obs steps, 16 action steps, ego map included),
with LeRobot 0.6.1's delta query and with our loader patch, measured in the same run."""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    p = subparsers.add_parser("loader", help="dataset sample loading time with and without the loader patch")
    p.add_argument("--root", required=True, type=Path, help="a dataset folder (LeRobotDataset root)")
    p.add_argument("--repo-id", default=None, help="repo id (default: read from the folder's provenance)")
    p.add_argument("--samples", type=int, default=40, help="random samples per measurement (default 40)")
    p.add_argument("--repeats", type=int, default=3, help="measurements per variant; median reported")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--skip-unpatched", action="store_true", help="only time the patched loader")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def _time_samples(dataset: Any, indices: list[int]) -> float:
    t0 = time.perf_counter()
    for i in indices:
        dataset[i]
    return 1e3 * (time.perf_counter() - t0) / len(indices)


def measure(
    root: Path, repo_id: str, samples: int, repeats: int, seed: int, unpatched: bool
) -> dict[str, Any]:
    import numpy as np
    import torch
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_matt.compat import loader_patch
    from lerobot_matt.dataset_builders.sampling import training_delta_timestamps

    torch.set_num_threads(1)
    dataset = LeRobotDataset(
        repo_id, root=root, delta_timestamps=training_delta_timestamps(), video_backend="pyav"
    )
    rng = np.random.default_rng(seed)
    indices = [int(i) for i in rng.integers(0, len(dataset), size=samples)]
    variants = [("patched", loader_patch.apply)] + ([("unpatched", loader_patch.remove)] if unpatched else [])
    runs: dict[str, list[float]] = {name: [] for name, _ in variants}
    was_installed = loader_patch.is_installed()
    try:
        for _ in range(repeats):  # interleaved, so both variants see the same machine load
            for name, install in variants:
                install()
                dataset[indices[0]]  # warm the per-reader column views
                runs[name].append(_time_samples(dataset, indices))
    finally:  # leave the patch as the user had it (LEROBOT_MATT_LOADER_PATCH=0 keeps it off)
        if was_installed:
            loader_patch.apply()
        else:
            loader_patch.remove()
    item = dataset[indices[0]]
    result: dict[str, Any] = {
        "root": str(root),
        "frames": len(dataset),
        "samples": samples,
        "repeats": repeats,
        "patched_ms_per_sample": statistics.median(runs["patched"]),
        "sample_shapes": {k: list(v.shape) for k, v in item.items() if hasattr(v, "shape") and v.ndim > 0},
    }
    if unpatched:
        result["unpatched_ms_per_sample"] = statistics.median(runs["unpatched"])
        result["speedup"] = result["unpatched_ms_per_sample"] / result["patched_ms_per_sample"]
    result["runs_ms"] = runs
    return result


def run(args: argparse.Namespace) -> int:
    from lerobot_matt.dataset_builders.store import read_build_meta

    repo_id = args.repo_id
    if repo_id is None:
        meta = read_build_meta(args.root)
        repo_id = meta["build_config"]["repo_id"] if meta else "local/dataset"
    result = measure(args.root, repo_id, args.samples, args.repeats, args.seed, not args.skip_unpatched)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        line = f"patched {result['patched_ms_per_sample']:.2f} ms/sample"
        if "unpatched_ms_per_sample" in result:
            slow, speedup = result["unpatched_ms_per_sample"], result["speedup"]
            line += f", LeRobot 0.6.1 {slow:.1f} ms/sample (x{speedup:.0f})"
        print(line)
    return 0
