"""An episode as a rerun recording: the world (map, agent path, beliefs with 2-sigma ellipses, true
targets) and the four ego-map channels over the ``frame_index`` / ``timestamp`` timelines, as
LeRobot's ``lerobot-dataset-viz`` names them."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from lerobot_matt.dataset_view.channels import EGO_CHANNEL_NAMES
from lerobot_matt.dataset_view.ellipse import covariance, ellipse_polyline
from lerobot_matt.dataset_view.episode import EpisodeView

WORLD = "world"
MAP = f"{WORLD}/map"
PATH = f"{WORLD}/agent/path"
POSE = f"{WORLD}/agent/pose"
HEADING = f"{WORLD}/agent/heading"
BELIEF_MEANS = f"{WORLD}/beliefs/mean"
BELIEF_ELLIPSES = f"{WORLD}/beliefs/ellipse_2sigma"
TRUE_TARGETS = f"{WORLD}/targets/true"
EGO = "ego_map"
ACTION_SERIES = "action"
REWARD_SERIES = "reward"
DETECTED_SERIES = "detected"
HEADING_PX = 12.0


def entity_paths(view: EpisodeView) -> list[str]:
    """The entities :func:`log_episode` writes for ``view``."""
    paths = [PATH, POSE, HEADING, BELIEF_MEANS, BELIEF_ELLIPSES, ACTION_SERIES, REWARD_SERIES]
    paths += [DETECTED_SERIES, *(f"{EGO}/{c}" for c in EGO_CHANNEL_NAMES)]
    if view.free is not None:
        paths += [MAP, TRUE_TARGETS]
    return sorted(paths)


def blueprint(view: EpisodeView) -> Any:
    import rerun.blueprint as rrb

    ego = [rrb.Spatial2DView(origin=f"{EGO}/{c}", name=c) for c in EGO_CHANNEL_NAMES]
    series = [rrb.TimeSeriesView(origin=p, name=p) for p in (ACTION_SERIES, REWARD_SERIES, DETECTED_SERIES)]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial2DView(origin=WORLD, name=f"episode {view.episode}: {view.task}"),
            rrb.Vertical(rrb.Grid(*ego), rrb.Vertical(*series)),
            column_shares=[3, 2],
        )
    )


def _log_frame(rec: Any, view: EpisodeView, t: int) -> None:
    import rerun as rr

    rec.set_time("frame_index", sequence=t)
    rec.set_time("timestamp", duration=t / view.fps)
    xy = view.state[: t + 1, :2]
    rec.log(PATH, rr.LineStrips2D([xy], colors=[[30, 110, 220]]))
    rec.log(POSE, rr.Points2D([xy[-1]], radii=3.0, colors=[[30, 110, 220]]))
    theta = view.state[t, 2]
    rec.log(
        HEADING,
        rr.Arrows2D(origins=[xy[-1]], vectors=[[HEADING_PX * np.cos(theta), HEADING_PX * np.sin(theta)]]),
    )
    slots = np.flatnonzero(view.mask[t])
    beliefs = view.targets[t, slots]
    rec.log(
        BELIEF_MEANS,
        rr.Points2D(beliefs[:, :2], radii=2.0, colors=[[230, 120, 0]], labels=[f"slot {k}" for k in slots]),
    )
    rec.log(
        BELIEF_ELLIPSES,
        rr.LineStrips2D(
            [ellipse_polyline(b[:2], c) for b, c in zip(beliefs, covariance(beliefs), strict=True)],
            colors=[[230, 120, 0]],
        ),
    )
    if view.true_targets is not None:
        rec.log(TRUE_TARGETS, rr.Points2D(view.true_targets[t], radii=2.5, colors=[[200, 0, 0]]))
    for c, name in enumerate(EGO_CHANNEL_NAMES):
        rec.log(f"{EGO}/{name}", rr.Image(view.ego_codes[t, c], color_model="L"))
    rec.log(ACTION_SERIES, rr.Scalars(view.action[t]))
    rec.log(REWARD_SERIES, rr.Scalars([view.reward[t]]))
    rec.log(DETECTED_SERIES, rr.Scalars([float(len(slots))]))


def log_episode(view: EpisodeView, save: Path | None = None, spawn: bool = False) -> Any:
    """Log every frame of ``view`` to a new recording; ``save`` writes it as an ``.rrd`` file."""
    import rerun as rr

    rec = rr.RecordingStream(f"lerobot_matt/episode_{view.episode}")
    if save is not None:
        save.parent.mkdir(parents=True, exist_ok=True)
        rec.save(save, default_blueprint=blueprint(view))
    elif spawn:
        rec.spawn(default_blueprint=blueprint(view))
    if view.free is not None:
        # Obstacles dark, free space light: the grid is indexed [y, x] like the world's pixel frame.
        rec.log(MAP, rr.Image(np.where(view.free, 235, 60).astype(np.uint8), color_model="L"), static=True)
    for t in range(view.length):
        _log_frame(rec, view, t)
    rec.flush()
    return rec
