"""The two figures of the paper, as PNG files (matplotlib, Agg backend: no display needed).

* ``plot_nll_over_time``: NLL over time of one episode per method (paper Figure 2).
* ``plot_trajectories``: trajectory snapshots with explored area, FoV, true targets and beliefs
  (paper Figure 3).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Ellipse

from lerobot_matt.envs.world import OccupancyMap
from lerobot_matt.evaluation.episode_metrics import EpisodeResult
from lerobot_matt.evaluation.evaluation_record import Snapshot

_OBSTACLE = np.array([0.25, 0.25, 0.25])
_FREE = np.array([1.0, 1.0, 1.0])
_KNOWN = np.array([0.80, 0.90, 1.0])
_FOV = np.array([1.0, 0.85, 0.35])


def plot_nll_over_time(results: Sequence[EpisodeResult], path: Path) -> Path:
    """Top: the paper's per-step NLL (summed over targets); bottom: the reference per-target NLL."""
    if not results:
        raise ValueError("plot_nll_over_time needs at least one episode")
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(10.5, 6.5), sharex=True)
    for r in results:
        t = np.arange(r.nll_paper.shape[0])
        top.plot(t, r.nll_paper, lw=1.2, label=r.method)
        bottom.plot(t, r.nll_reference, lw=1.2, label=r.method)
    seed = results[0].seed
    top.set_title(
        f"NLL over time, seed {seed} (paper formula: sum over targets, undetected as "
        + r"$N(0, \bar\Sigma)$)"
    )
    top.set_ylabel("NLL")
    bottom.set_title(
        "reference per-target NLL (Kalman belief, eigenvalues clipped to 250²), mean over targets"
    )
    bottom.set_ylabel("NLL per target")
    bottom.set_xlabel("timestep")
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    top.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)  # outside: never hides a curve
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _background(occupancy: OccupancyMap, shot: Snapshot) -> np.ndarray:
    img = np.where(occupancy.free[..., None], _FREE, _OBSTACLE)
    img[shot.known & occupancy.free] = _KNOWN
    fov = shot.fov_mask & occupancy.free
    img[fov] = 0.5 * img[fov] + 0.5 * _FOV
    return img


def _draw_snapshot(ax: plt.Axes, occupancy: OccupancyMap, result: EpisodeResult, shot: Snapshot) -> None:
    ax.imshow(_background(occupancy, shot), interpolation="nearest")
    path = result.pose[: shot.step + 1]
    ax.plot(path[:, 0], path[:, 1], color="tab:blue", lw=0.9)
    x, y, th = shot.pose
    ax.plot([x], [y], marker="o", color="tab:blue", ms=4)
    ax.annotate(
        "",
        xy=(x + 25 * np.cos(th), y + 25 * np.sin(th)),
        xytext=(x, y),
        arrowprops={"arrowstyle": "->", "color": "tab:blue", "lw": 1.0},
    )
    true = shot.target_pos[shot.exists]
    ax.scatter(true[:, 0], true[:, 1], marker="x", color="tab:red", s=22, lw=1.2)
    for j in np.flatnonzero(shot.detected & shot.exists):
        lam, vec = np.linalg.eigh(shot.cov[j])
        # 2-sigma ellipse, at least 6 px wide so a well-tracked target (sigma ~0.5 px) stays visible.
        w, h = np.maximum(4.0 * np.sqrt(np.maximum(lam[::-1], 0.0)), 6.0)
        angle = float(np.degrees(np.arctan2(vec[1, 1], vec[0, 1])))
        ax.add_patch(Ellipse(tuple(shot.mu[j]), w, h, angle=angle, fill=False, color="tab:green", lw=1.2))
    # Ellipses of long-unobserved targets can be larger than the map; keep the map's frame.
    ax.set_xlim(-0.5, occupancy.width - 0.5)
    ax.set_ylim(occupancy.height - 0.5, -0.5)
    ax.set_title(f"{result.method}  t = {shot.step}", fontsize=8)
    ax.set_xticks([])
    ax.set_yticks([])


def plot_trajectories(results: Sequence[EpisodeResult], occupancy: OccupancyMap, path: Path) -> Path:
    """One row per method, one column per snapshot; blue: path and agent, yellow: FoV, light blue:
    explored, red x: true targets, green: 2-sigma ellipses of the detected set."""
    rows = [r for r in results if r.snapshots]
    if not rows:
        raise ValueError("plot_trajectories needs episodes recorded with snapshots")
    n_cols = max(len(r.snapshots) for r in rows)
    aspect = occupancy.height / occupancy.width
    size = (3.2 * n_cols, len(rows) * (3.2 * aspect + 0.35) + 0.4)
    fig, axes = plt.subplots(len(rows), n_cols, figsize=size, squeeze=False)
    for i, r in enumerate(rows):
        for j in range(n_cols):
            ax = axes[i][j]
            if j < len(r.snapshots):
                _draw_snapshot(ax, occupancy, r, r.snapshots[j])
            else:
                ax.axis("off")
    fig.suptitle(f"trajectory snapshots, seed {rows[0].seed}", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
