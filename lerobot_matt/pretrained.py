"""The trained model this repository ships: ``pretrained/matt_diff_cpu`` (cpu preset, procedural plans).

It lives in the source tree, not in the installed package (a wheel would carry 5 MB of weights for a
feature most users reach through the repository), so it is found relative to this file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Final

SHIPPED_MATT_DIFF = Path(__file__).resolve().parents[1] / "pretrained" / "matt_diff_cpu"


def shipped_matt_diff() -> Path:
    """The shipped checkpoint folder; a clear error when this is not a source checkout."""
    if not (SHIPPED_MATT_DIFF / "config.json").is_file():
        raise FileNotFoundError(
            f"the shipped model is not at {SHIPPED_MATT_DIFF}: it comes with a clone of the repository "
            "(pretrained/matt_diff_cpu), not with the installed package"
        )
    return SHIPPED_MATT_DIFF


# The figures the shipped model documents (figures.json) and the slow test re-checks: 2 episodes on a
# procedural plan no build uses, under the dynamics the model was trained with.
FIGURES_MAP = "procedural:900001"
FIGURES_SEEDS = (0, 1)
FIGURES_PROTOCOL: Final = "reference"
FIGURES_STEPS = 300
FIGURE_KEYS = ("collision_freeze", "collision_terminated", "targets_ever_detected", "explored_fraction")


def write_figures(model_dir: Path, out_dir: Path) -> Path:
    """Evaluate ``model_dir`` with safe sampling on the documented episodes; write ``figures.json`` there."""
    import json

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
    )
    out = evaluate(cfg)
    episodes = [
        {
            "seed": e.seed,
            **{k: e.behaviour[k] for k in FIGURE_KEYS},
            "nll": e.paper["nll"],
            "entropy": e.paper["entropy"],
        }
        for e in out.episodes
    ]
    figures = {
        "map": FIGURES_MAP,
        "seeds": list(FIGURES_SEEDS),
        "protocol": FIGURES_PROTOCOL,
        "max_steps": FIGURES_STEPS,
        "episodes": episodes,
    }
    path = model_dir / "figures.json"
    path.write_text(json.dumps(figures, indent=1) + "\n")
    return path


if __name__ == "__main__":
    import sys

    import torch

    torch.set_num_threads(1)
    print(
        write_figures(Path(sys.argv[1]) if len(sys.argv) > 1 else SHIPPED_MATT_DIFF, Path("outputs/figures"))
    )
