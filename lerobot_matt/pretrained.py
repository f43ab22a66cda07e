"""The trained model this repository ships: ``pretrained/matt_diff_cpu`` (cpu preset, procedural plans).

It lives in the source tree, not in the installed package (a wheel would carry 5 MB of weights for a
feature most users reach through the repository), so it is found relative to this file.

``figures.json`` next to the weights documents the model's closed-loop behaviour on a few episodes of a
procedural plan that no build uses, and the band its slow test holds it to. A closed loop amplifies
float rounding: the same weights on another CPU (or under another ATen kernel set) take other paths
after a few dozen steps, so per-episode figures are not reproducible across machines. What is: no
collision and no freeze (safe sampling's guarantee) and the aggregate figures within a band. The band is
measured, not guessed: the episodes are run under every ATen kernel set this CPU offers
(``ATEN_CPU_CAPABILITY``) and several sampling seeds, and the band is their mean ± 4 std.

``README.md`` is the model's Hub card (``lerobot_matt.model_card``), made from the folder's files and
``eval_results.json``: the ``results.json`` of the model's ``lerobot-matt evaluate`` run on the paper's
evaluation episodes, which ``--results`` copies in once its recorded weights and config are the model's.
A retrained model (``make ship``) therefore needs its own evaluation first; the error says which.

    python -m lerobot_matt.pretrained [MODEL_DIR] [--results RESULTS_JSON]   # README.md, then figures.json
    python -m lerobot_matt.pretrained [MODEL_DIR] --card-only                  # README.md only (a second)
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, Final

SHIPPED_MATT_DIFF = Path(__file__).resolve().parents[1] / "pretrained" / "matt_diff_cpu"


def shipped_matt_diff() -> Path:
    """The shipped checkpoint folder; a clear error when this is not a source checkout."""
    if not (SHIPPED_MATT_DIFF / "config.json").is_file():
        raise FileNotFoundError(
            f"the shipped model is not at {SHIPPED_MATT_DIFF}: it comes with a clone of the repository "
            "(pretrained/matt_diff_cpu), not with the installed package"
        )
    return SHIPPED_MATT_DIFF


# The episodes figures.json documents: a procedural plan no build uses, under the dynamics the model
# was trained with.
FIGURES_MAP = "procedural:900001"
FIGURES_SEEDS = (0, 1, 2, 3)
FIGURES_PROTOCOL: Final = "reference"
FIGURES_STEPS = 250
FIGURE_KEYS = ("collision_freeze", "collision_terminated", "targets_ever_detected", "explored_fraction")
# The aggregates the band bounds: targets ever detected (summed over the episodes), mean explored.
BAND_KEYS = ("targets_ever_detected", "explored_fraction")
BAND_SAMPLING_SEEDS = (0, 1, 2)
BAND_STDS = 4.0
# Below this half width a band would pin a value the runs merely happened to share.
BAND_MIN_HALF_WIDTH = {"targets_ever_detected": 1.0, "explored_fraction": 0.05}


def figure_episodes(model_dir: Path, out_dir: Path, sampling_seed: int = 0) -> list[dict[str, float]]:
    """Evaluate ``model_dir`` with its default (safe) sampling on the documented episodes, in-process."""
    from lerobot_matt.evaluation.config import EvaluateConfig, parse_methods
    from lerobot_matt.evaluation.runner import evaluate

    cfg = EvaluateConfig(
        map_spec=FIGURES_MAP,
        methods=parse_methods(f"matt_diff_safe={model_dir}"),
        seeds=FIGURES_SEEDS,
        protocol=FIGURES_PROTOCOL,
        max_steps=FIGURES_STEPS,
        out_dir=out_dir,
        n_snapshots=1,
        progress=False,
        sampling_seed=sampling_seed,
    )
    return [
        {"seed": e.seed, **{k: float(e.behaviour[k]) for k in FIGURE_KEYS}} for e in evaluate(cfg).episodes
    ]


def aggregates(episodes: Sequence[dict[str, float]]) -> dict[str, float]:
    """The banded figures of one run: targets ever detected (sum) and explored fraction (mean)."""
    return {
        "targets_ever_detected": float(sum(e["targets_ever_detected"] for e in episodes)),
        "explored_fraction": float(sum(e["explored_fraction"] for e in episodes) / len(episodes)),
    }


def available_capabilities() -> tuple[str, ...]:
    """The ATen kernel sets this CPU can run (``ATEN_CPU_CAPABILITY`` values)."""
    flags: set[str] = set()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("flags"):
                flags = set(line.split(":", 1)[1].split())
                break
    caps = ["default"]
    if "avx2" in flags:
        caps.append("avx2")
    # ATen's AVX-512 kernels need these four (an Illegal instruction otherwise).
    if {"avx512f", "avx512bw", "avx512vl", "avx512dq"} <= flags:
        caps.append("avx512")
    return tuple(caps)


def run_under(capability: str, model_dir: Path, out_dir: Path, sampling_seed: int) -> list[dict[str, float]]:
    """``figure_episodes`` in a fresh interpreter whose ATen kernels are ``capability``'s (ATen reads
    ``ATEN_CPU_CAPABILITY`` once, at import)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    result = out_dir / "episodes.json"
    env = {**os.environ, "ATEN_CPU_CAPABILITY": capability, "OMP_NUM_THREADS": "1", "HF_HUB_OFFLINE": "1"}
    cmd = [sys.executable, "-m", "lerobot_matt.pretrained", str(model_dir), "--episodes-only"]
    cmd += ["--sampling-seed", str(sampling_seed), "--out", str(out_dir)]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"figures under ATEN_CPU_CAPABILITY={capability} failed:\n{proc.stderr[-3000:]}")
    episodes: list[dict[str, float]] = json.loads(result.read_text())
    return episodes


def band_from_runs(runs: Sequence[dict[str, float]]) -> dict[str, list[float]]:
    """``[lo, hi]`` per banded figure: mean ± ``BAND_STDS`` sample std over the runs (at least
    ``BAND_MIN_HALF_WIDTH``), clipped to what the figure can take."""
    if len(runs) < 2:
        raise ValueError(f"a band needs at least 2 runs, got {len(runs)}")
    band: dict[str, list[float]] = {}
    for key in BAND_KEYS:
        values = [r[key] for r in runs]
        mean = sum(values) / len(values)
        std = math.sqrt(sum((v - mean) ** 2 for v in values) / (len(values) - 1))
        half = max(BAND_STDS * std, BAND_MIN_HALF_WIDTH[key])
        hi = mean + half if key != "explored_fraction" else min(1.0, mean + half)
        band[key] = [max(0.0, mean - half), hi]
    return band


def write_figures(
    model_dir: Path,
    out_dir: Path,
    capabilities: Sequence[str] | None = None,
    sampling_seeds: Sequence[int] = BAND_SAMPLING_SEEDS,
    workers: int = 2,
) -> Path:
    """Run the documented episodes under every kernel set and sampling seed; write ``figures.json``."""
    caps = tuple(capabilities) if capabilities is not None else available_capabilities()
    settings = [(cap, seed) for cap in caps for seed in sampling_seeds]
    # Each run is a subprocess with one torch thread: run `workers` of them at a time.
    with ThreadPoolExecutor(max_workers=workers) as pool:
        outcomes = list(
            pool.map(lambda s: run_under(s[0], model_dir, out_dir / f"{s[0]}_s{s[1]}", s[1]), settings)
        )
    runs: list[dict[str, Any]] = []
    for (cap, seed), episodes in zip(settings, outcomes, strict=True):
        runs.append({"capability": cap, "sampling_seed": seed, **aggregates(episodes)})
        print(f"{cap} sampling seed {seed}: {runs[-1]}", flush=True)
    first = outcomes[0]
    figures = {
        "map": FIGURES_MAP,
        "seeds": list(FIGURES_SEEDS),
        "protocol": FIGURES_PROTOCOL,
        "max_steps": FIGURES_STEPS,
        "episodes": first,  # the first kernel set at sampling seed 0, for reading; the band is the check
        "band": {
            "rule": f"mean ± {BAND_STDS:g} std over the runs (at least {BAND_MIN_HALF_WIDTH})",
            **band_from_runs(runs),
        },
        "runs": runs,
    }
    path = model_dir / "figures.json"
    path.write_text(json.dumps(figures, indent=1) + "\n")
    return path


def main(argv: Sequence[str] | None = None) -> None:
    import argparse

    import torch

    parser = argparse.ArgumentParser(prog="python -m lerobot_matt.pretrained", description=__doc__)
    parser.add_argument("model", nargs="?", type=Path, default=SHIPPED_MATT_DIFF)
    parser.add_argument("--out", type=Path, default=Path("outputs/figures"))
    parser.add_argument("--episodes-only", action="store_true", help="one run, to OUT/episodes.json")
    parser.add_argument("--sampling-seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2, help="runs at a time (default 2)")
    parser.add_argument(
        "--results",
        type=Path,
        default=None,
        help="the lerobot-matt evaluate results.json of this model for its card, copied to "
        "MODEL/eval_results.json (default: the one already there)",
    )
    parser.add_argument("--card-only", action="store_true", help="write README.md only, not figures.json")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    if args.episodes_only:
        episodes = figure_episodes(args.model, args.out / "eval", args.sampling_seed)
        (args.out / "episodes.json").write_text(json.dumps(episodes, indent=1) + "\n")
        return
    from lerobot_matt.model_card import ModelCardError, write_card

    # The card first: a missing or stale evaluation fails in a second, the figures take minutes.
    try:
        print(write_card(args.model, args.results))
    except ModelCardError as exc:
        raise SystemExit(f"python -m lerobot_matt.pretrained: {exc}") from None
    if not args.card_only:
        print(write_figures(args.model, args.out, workers=args.workers))


if __name__ == "__main__":
    main()
