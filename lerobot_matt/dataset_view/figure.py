"""One frame of an episode as a matplotlib figure: the same content ``rerun_log`` logs (map, agent path,
beliefs with 2-sigma ellipses, true targets; the four ego-map channels), for docs and headless machines."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lerobot_matt.dataset_view.channels import EGO_CHANNEL_NAMES
from lerobot_matt.dataset_view.ellipse import N_SIGMA, covariance, ellipse_polyline
from lerobot_matt.dataset_view.episode import EpisodeView


def save_figure(view: EpisodeView, frame: int, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = frame % view.length
    fig = plt.figure(figsize=(12, 6), dpi=100)
    grid = fig.add_gridspec(2, 4, width_ratios=[2, 2, 1, 1])
    world = fig.add_subplot(grid[:, :2])
    if view.free is not None:
        world.imshow(np.where(view.free, 0.92, 0.25), cmap="gray", vmin=0, vmax=1, origin="upper")
    xy = view.state[: t + 1, :2]
    world.plot(xy[:, 0], xy[:, 1], color="tab:blue", lw=1.2, label="agent path")
    world.plot(*xy[-1], "o", color="tab:blue", ms=5)
    slots = np.flatnonzero(view.mask[t])
    beliefs = view.targets[t, slots]
    for k, (b, c) in enumerate(zip(beliefs, covariance(beliefs), strict=True)):
        ring = ellipse_polyline(b[:2], c)
        world.plot(
            ring[:, 0],
            ring[:, 1],
            color="tab:orange",
            lw=1.0,
            label=f"{N_SIGMA:g}σ belief" if k == 0 else None,
        )
        world.plot(*b[:2], "+", color="tab:orange", ms=8)
    if view.true_targets is not None:
        tt = view.true_targets[t]
        world.plot(tt[:, 0], tt[:, 1], "x", color="tab:red", ms=7, mew=2, label="true targets")
    if view.free is None:
        world.invert_yaxis()  # image frame: y down, like the map
    world.set_aspect("equal")
    world.legend(loc="lower right", fontsize=8)
    world.set_title(f"episode {view.episode} ({view.task}), frame {t}/{view.length - 1}")
    for c, name in enumerate(EGO_CHANNEL_NAMES):
        ax = fig.add_subplot(grid[c // 2, 2 + c % 2])
        ax.imshow(view.ego_codes[t, c], cmap="gray", vmin=0, vmax=255)
        ax.set_title(f"ego map: {name}", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
