"""Measure the candidate storages of the ego map on the same real episodes (``perf build --compare-storage``).

Variants: ``float32`` array (the env's values), ``uint8`` array (codes, what the builder stores) and a
3-channel PNG ``image`` of channels 0-2 (a lower bound for image storage: LeRobot 0.6.1 rejects a
4-channel image). For each: bytes per frame on disk, LeRobot write time, the size of the Arrow cache
that ``datasets`` builds when the dataset is loaded, and ms per training sample with the loader patch.
"""

from __future__ import annotations

import shutil
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_matt.dataset_builders.features import OBS_EGO_MAP, dataset_features, decode_ego_map_np

VARIANTS = ("float32", "uint8", "png_rgb")


def _features(variant: str) -> dict[str, dict[str, Any]]:
    features = dataset_features(6)
    if variant == "float32":
        features[OBS_EGO_MAP] = {**features[OBS_EGO_MAP], "dtype": "float32"}
    elif variant == "png_rgb":
        features[OBS_EGO_MAP] = {
            "dtype": "image",
            "shape": (128, 128, 3),
            "names": ["height", "width", "channel"],
        }
    return features


def _ego(variant: str, codes: np.ndarray) -> np.ndarray:
    if variant == "float32":
        return decode_ego_map_np(codes)
    if variant == "png_rgb":
        return np.ascontiguousarray(codes[:3].transpose(1, 2, 0))
    return codes


def _size(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def compare(records: list[Any], samples: int = 30, seed: int = 0) -> dict[str, Any]:
    """``records``: ``DatasetEpisode`` list (uint8 ego codes). Returns one row of figures per variant."""
    import datasets
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_matt.dataset_builders.sampling import training_delta_timestamps

    n_frames = sum(r.length for r in records)
    scratch = Path(tempfile.mkdtemp(prefix="matt_storage_"))
    old_cache = datasets.config.HF_DATASETS_CACHE
    out: dict[str, Any] = {"frames": n_frames, "episodes": len(records)}
    datasets.disable_progress_bars()
    try:
        for variant in VARIANTS:
            root = scratch / variant
            datasets.config.HF_DATASETS_CACHE = scratch / f"cache_{variant}"
            t0 = time.perf_counter()
            ds = LeRobotDataset.create(
                "perf/storage",
                fps=10,
                features=_features(variant),
                root=root,
                use_videos=False,
                video_backend="pyav",
            )
            for record in records:
                for t in range(record.length):
                    frame = record.frame(t)
                    frame[OBS_EGO_MAP] = _ego(variant, frame[OBS_EGO_MAP])
                    ds.add_frame(frame)
                ds.save_episode()
            ds.finalize()
            write_s = time.perf_counter() - t0
            loaded = LeRobotDataset(
                "perf/storage", root=root, delta_timestamps=training_delta_timestamps(), video_backend="pyav"
            )
            rng = np.random.default_rng(seed)
            idx = [int(i) for i in rng.integers(0, len(loaded), size=samples)]
            loaded[idx[0]]
            times = []
            for _ in range(3):
                t1 = time.perf_counter()
                for i in idx:
                    loaded[i]
                times.append(1e3 * (time.perf_counter() - t1) / samples)
            item = loaded[idx[0]]
            out[variant] = {
                "bytes_per_frame_on_disk": _size(root) / n_frames,
                "write_ms_per_frame": 1e3 * write_s / n_frames,
                "arrow_cache_bytes_per_frame": _size(scratch / f"cache_{variant}") / n_frames,
                "sample_ms_patched": statistics.median(times),
                "ego_tensor": f"{item[OBS_EGO_MAP].dtype} {tuple(item[OBS_EGO_MAP].shape)}",
            }
    finally:
        datasets.config.HF_DATASETS_CACHE = old_cache
        shutil.rmtree(scratch, ignore_errors=True)
    return out
