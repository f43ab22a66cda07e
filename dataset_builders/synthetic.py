"""A small stand-in world that produces episodes with the dataset's features, without the env.

Used by the builder tests and by ``perf build --source synthetic`` to exercise the writer, resume and
Hub paths on realistic-looking frames (coherent binary maps, a quantised visit channel, moving targets).
It is not the tracking model: no occlusion, no Kalman filter; the real rollouts come from
``episode_source.py``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from lerobot_matt.dataset_builders.dataset_episode import COLUMNS, DatasetEpisode, stack_frames
from lerobot_matt.dataset_builders.features import EGO_SIZE, encode_ego_map
from lerobot_matt.dataset_builders.plan import EpisodeSpec

_WORLD = 256
_FOV_RADIUS = 40
_SIGMA_BAR = 50.0


def _floor_plan(rng: np.random.Generator, spec: EpisodeSpec) -> np.ndarray:
    if spec.map_spec.lower().endswith(".png"):
        from PIL import Image

        img = np.asarray(Image.open(spec.map_spec).convert("L").resize((_WORLD, _WORLD)))
        return img > 127
    free = np.ones((_WORLD, _WORLD), dtype=bool)
    free[:4], free[-4:], free[:, :4], free[:, -4:] = False, False, False, False
    for _ in range(6):  # a few rectangular obstacles
        y, x = rng.integers(20, _WORLD - 60, size=2)
        h, w = rng.integers(10, 40, size=2)
        free[y : y + h, x : x + w] = False
    return free


def synthetic_episode(spec: EpisodeSpec, n_slots: int) -> DatasetEpisode:
    """A deterministic episode for ``spec`` (seeded by ``spec.episode_seed``)."""
    rng = np.random.default_rng(spec.episode_seed)
    free = _floor_plan(np.random.default_rng(spec.map_seed or 0), spec)
    known = np.zeros_like(free)
    visits = np.zeros(free.shape, dtype=np.int32)
    yy, xx = np.mgrid[-_FOV_RADIUS : _FOV_RADIUS + 1, -_FOV_RADIUS : _FOV_RADIUS + 1]
    disk = yy**2 + xx**2 <= _FOV_RADIUS**2
    pad = EGO_SIZE  # the ego window covers 256 px = 2 * EGO_SIZE around the agent
    n_targets = int(rng.integers(3, n_slots + 1))
    targets = rng.uniform(30, _WORLD - 30, size=(n_targets, 2))
    ys, xs = np.nonzero(free[40:-40, 40:-40])
    k = int(rng.integers(len(ys)))
    pos = np.array([xs[k] + 40.0, ys[k] + 40.0])
    vel: np.ndarray = np.zeros(2)
    mu = np.zeros((n_slots, 2))
    cov = np.tile(np.eye(2) * _SIGMA_BAR**2, (n_slots, 1, 1))
    detected = np.zeros(n_slots, dtype=bool)
    out: dict[str, list[np.ndarray]] = {k: [] for k in COLUMNS}
    for _t in range(spec.max_steps):
        ix, iy = int(pos[0]), int(pos[1])
        y0, y1, x0, x1 = iy - _FOV_RADIUS, iy + _FOV_RADIUS + 1, ix - _FOV_RADIUS, ix + _FOV_RADIUS + 1
        fov = np.zeros_like(free)
        cy0, cx0 = max(0, -y0), max(0, -x0)
        sy, sx = slice(max(0, y0), min(_WORLD, y1)), slice(max(0, x0), min(_WORLD, x1))
        fov[sy, sx] = disk[cy0 : cy0 + sy.stop - sy.start, cx0 : cx0 + sx.stop - sx.start]
        fov &= free
        known |= fov
        visits += fov
        scale = max(1.0, float(visits.max()))
        code = np.zeros((4, _WORLD + 2 * pad, _WORLD + 2 * pad), dtype=np.float32)
        inner = (slice(None), slice(pad, pad + _WORLD), slice(pad, pad + _WORLD))
        code[inner] = np.stack(
            [known & free, ~known & free, np.floor(np.minimum(visits * (255.0 / scale), 255.0)), fov]
        )
        window = code[:, iy : iy + 2 * pad : 2, ix : ix + 2 * pad : 2].copy()
        window[2] = window[2].astype(np.float32) / np.float32(255.0)
        # targets: Brownian walk, detected when inside the FoV disk
        targets = np.clip(targets + rng.normal(0, 1.0, targets.shape), 5, _WORLD - 5)
        seen = np.linalg.norm(targets - pos, axis=1) <= _FOV_RADIUS
        det_now = np.zeros(n_slots, dtype=bool)
        det_now[:n_targets] = seen
        mu[:n_targets][seen] = targets[seen] + rng.normal(0, 0.5, (int(seen.sum()), 2))
        cov[det_now] = np.eye(2) * 4.0
        cov[~det_now] += np.eye(2) * 1.0
        detected |= det_now
        tgt = np.zeros((n_slots, 5), dtype=np.float32)
        tgt[:, 0:2] = np.where(detected[:, None], mu, 0.0)
        tgt[:, 2] = np.where(detected, cov[:, 0, 0], _SIGMA_BAR**2)
        tgt[:, 3] = np.where(detected, cov[:, 0, 1], 0.0)
        tgt[:, 4] = np.where(detected, cov[:, 1, 1], _SIGMA_BAR**2)
        # action: momentum random walk, moves into walls rejected
        vel = np.clip(0.8 * vel + rng.normal(0, 3.0, 2), -10, 10)
        action = vel.astype(np.float32)
        nxt = pos + action
        if free[int(np.clip(nxt[1], 0, _WORLD - 1)), int(np.clip(nxt[0], 0, _WORLD - 1))]:
            pos = nxt
        else:
            vel = -vel
        logdet = np.linalg.slogdet(cov[detected])[1] if detected.any() else np.zeros(0)
        out["state"].append(np.array([pos[0], pos[1], np.arctan2(vel[1], vel[0])], dtype=np.float32))
        out["targets"].append(tgt)
        out["mask"].append(detected.astype(np.float32))
        out["ego"].append(encode_ego_map(window))
        out["action"].append(action)
        out["r"].append(np.array([-0.1 * float(logdet.sum())], dtype=np.float32))
    frames = stack_frames(out)
    provenance: dict[str, Any] = {
        "source": "synthetic",
        "map_id": Path(spec.map_spec).stem if spec.map_spec.endswith(".png") else "procedural",
        "n_targets": n_targets,
        "end_reason": "max_steps",
        "env_params": {"world_px": _WORLD, "fov_radius_px": _FOV_RADIUS},
    }
    return DatasetEpisode(spec=spec, frames=frames, provenance=provenance)
