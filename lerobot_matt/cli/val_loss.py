"""``lerobot-matt val-loss``: the training objective of every checkpoint of a ``lerobot-train`` run on
held-out episodes, with the training loss from its log, as a table, JSON and a PNG curve.

The held-out windows, the diffusion noise and the timesteps are the same for every checkpoint (fixed
seeds), so the curve differs only by the weights. It can run while the training is still going: each
call evaluates the checkpoints that exist then (and skips those already in ``--out``).
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path
from typing import Any

_LOG_LINE = re.compile(r"ot_train\.py:\d+ step:\S+ .*?loss:([0-9.]+)")


def train_losses(log: Path, log_freq: int) -> list[tuple[int, float]]:
    """(step, loss) from lerobot-train's log lines ``step:1K ... loss:0.123``, one every ``log_freq``
    steps (the printed step is rounded to thousands, so the line count gives the step)."""
    text = log.read_text(errors="replace").replace("\r", "\n")
    return [((i + 1) * log_freq, float(m.group(1))) for i, m in enumerate(_LOG_LINE.finditer(text))]


def checkpoints(train_dir: Path) -> list[tuple[int, Path]]:
    """(step, pretrained_model dir) of every numbered checkpoint of a lerobot-train output dir."""
    root = train_dir / "checkpoints"
    if not root.is_dir():
        raise FileNotFoundError(f"{root} not found: {train_dir} is not a lerobot-train output dir")
    out = []
    for d in root.iterdir():
        if d.name.isdigit() and (d / "pretrained_model" / "config.json").is_file():
            out.append((int(d.name), d / "pretrained_model"))
    return sorted(out)


def validation_loss(pretrained: Path, root: Path, windows: int, batch_size: int, seed: int = 0) -> float:
    """Mean training loss of the checkpoint on ``windows`` evenly spaced held-out windows."""
    import torch
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.datasets.factory import resolve_delta_timestamps
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
    from lerobot.policies.factory import get_policy_class, make_pre_post_processors

    import lerobot_matt  # noqa: F401  (registers the policies, applies the loader patch)

    cfg = PreTrainedConfig.from_pretrained(str(pretrained))
    cfg.device = "cpu"
    policy: Any = get_policy_class(cfg.type).from_pretrained(str(pretrained), config=cfg)
    policy.eval()
    pre, _ = make_pre_post_processors(cfg, pretrained_path=str(pretrained))
    meta = LeRobotDatasetMetadata(root.name, root=root)
    dataset = LeRobotDataset(root.name, root=root, delta_timestamps=resolve_delta_timestamps(cfg, meta))
    n = len(dataset)
    idx = torch.linspace(0, n - 1, min(windows, n)).round().long().tolist()
    total, count = 0.0, 0
    gen_state = torch.random.get_rng_state()
    torch.manual_seed(seed)
    try:
        with torch.no_grad():
            for start in range(0, len(idx), batch_size):
                items = [dataset[i] for i in idx[start : start + batch_size]]
                batch: dict = {
                    k: torch.stack([it[k] for it in items])
                    for k in items[0]
                    if isinstance(items[0][k], torch.Tensor)
                }
                if "task" in items[0]:  # as in training: a policy may read the episode's task
                    batch["task"] = [it["task"] for it in items]
                batch = pre(batch)
                loss, _ = policy.forward(batch)
                total += float(loss) * len(items)
                count += len(items)
    finally:
        torch.random.set_rng_state(gen_state)
    return total / count


def plot(path: Path, train: list[tuple[int, float]], val: list[tuple[int, float]], title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.6), dpi=120)
    if train:
        ax.plot(*zip(*train, strict=True), label="training loss (lerobot-train log)", color="tab:blue")
    if val:
        ax.plot(*zip(*val, strict=True), "o-", label="held-out loss (val-loss)", color="tab:orange")
    ax.set_xlabel("training step")
    ax.set_ylabel("diffusion loss (epsilon MSE)")
    ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("val-loss", help="held-out loss of every checkpoint of a lerobot-train run")
    p.add_argument("--train-dir", required=True, type=Path, help="lerobot-train --output_dir")
    p.add_argument("--root", required=True, type=Path, help="held-out dataset (build-dataset --root)")
    p.add_argument("--train-log", type=Path, default=None, help="lerobot-train's stdout, for the train curve")
    p.add_argument("--log-freq", type=int, default=100, help="lerobot-train --log_freq of that log")
    p.add_argument("--windows", type=int, default=512, help="held-out windows per checkpoint")
    p.add_argument("--batch-size", type=int, default=64)
    p.add_argument("--out", required=True, type=Path, help="folder for val_loss.json and loss_curve.png")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import torch

    torch.set_num_threads(1)
    args.out.mkdir(parents=True, exist_ok=True)
    result_path = args.out / "val_loss.json"
    done: dict[str, float] = {}
    if result_path.is_file():
        done = {str(k): float(v) for k, v in json.loads(result_path.read_text())["val"].items()}
    for step, pretrained in checkpoints(args.train_dir):
        if str(step) not in done:
            done[str(step)] = validation_loss(pretrained, args.root, args.windows, args.batch_size)
            print(f"step {step}: held-out loss {done[str(step)]:.4f}", flush=True)
    val = sorted((int(k), v) for k, v in done.items())
    train = train_losses(args.train_log, args.log_freq) if args.train_log is not None else []
    result_path.write_text(json.dumps({"val": dict(done), "train": train, "windows": args.windows}, indent=1))
    plot(args.out / "loss_curve.png", train, val, f"{args.train_dir.name} on {args.root.name}")
    best = min(val, key=lambda sv: sv[1]) if val else None
    print(f"{len(val)} checkpoints; lowest held-out loss {best[1]:.4f} at step {best[0]}" if best else "none")
    return 0
