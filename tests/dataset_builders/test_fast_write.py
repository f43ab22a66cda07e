import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
from lerobot.datasets.compute_stats import aggregate_stats
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_matt.compat.fast_write import fast_save_episode
from lerobot_matt.dataset_builders.dataset_episode import DatasetEpisode, ego_map_stats, with_stats
from lerobot_matt.dataset_builders.features import OBS_EGO_MAP, dataset_features, decode_ego_map_np
from lerobot_matt.dataset_builders.plan import EpisodeSpec
from lerobot_matt.dataset_builders.synthetic import synthetic_episode

EGO_STATS_PREFIX = f"stats/{OBS_EGO_MAP}/"


def _records() -> list[DatasetEpisode]:
    features = dataset_features(6)
    out = []
    for i, (expert, task) in enumerate(
        [("frontier", "frontier exploration"), ("time", "time-based hybrid")] * 2
    ):
        spec = EpisodeSpec(i, expert, task, "procedural", 100 + i, 1000 + i, 15 + 3 * i)
        out.append(with_stats(synthetic_episode(spec, 6), features))
    return out


def _write(root: Path, records: list[DatasetEpisode], fast: bool) -> None:
    ds = LeRobotDataset.create(
        "t/fast", fps=10, features=dataset_features(6), root=root, use_videos=False, video_backend="pyav"
    )
    for record in records:
        for t in range(record.length):
            ds.add_frame(record.frame(t))
        if fast:
            fast_save_episode(ds, record.stats)
        else:
            ds.save_episode()
    ds.finalize()


def test_fast_save_episode_writes_lerobots_files_except_the_ego_map_stats(tmp_path: Path) -> None:
    records = _records()
    plain, fast = tmp_path / "plain", tmp_path / "fast"
    _write(plain, records, fast=False)
    _write(fast, records, fast=True)
    files = sorted(p.relative_to(plain) for p in plain.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(fast) for p in fast.rglob("*") if p.is_file())
    for rel in files:
        a, b = plain / rel, fast / rel
        if rel.suffix == ".parquet":
            ta, tb = pq.read_table(a), pq.read_table(b)
            keep = [c for c in ta.column_names if not c.startswith(EGO_STATS_PREFIX)]
            assert keep == [c for c in tb.column_names if not c.startswith(EGO_STATS_PREFIX)], rel
            assert ta.select(keep).equals(tb.select(keep)), rel
        elif rel.name == "stats.json":
            sa, sb = json.loads(a.read_text()), json.loads(b.read_text())
            assert sa.pop(OBS_EGO_MAP).keys() == sb[OBS_EGO_MAP].keys()
            sb.pop(OBS_EGO_MAP)
            assert sa == sb
        elif rel.suffix == ".json":
            assert json.loads(a.read_text()) == json.loads(b.read_text()), rel
        else:
            assert a.read_bytes() == b.read_bytes(), rel
    stored = json.loads((fast / "meta" / "stats.json").read_text())[OBS_EGO_MAP]
    expected = aggregate_stats([r.stats for r in records])[OBS_EGO_MAP]
    for key, value in expected.items():
        np.testing.assert_allclose(np.asarray(stored[key]), value, rtol=1e-12, atol=0)


def test_ego_map_stats_are_exact_per_channel_values() -> None:
    codes = _records()[0].frames[OBS_EGO_MAP]
    decoded = decode_ego_map_np(codes).astype(np.float64)
    stats = ego_map_stats(codes)
    assert stats["mean"].shape == (4, 1, 1) and stats["count"].tolist() == [codes.shape[0]]
    np.testing.assert_allclose(stats["mean"][:, 0, 0], decoded.mean(axis=(0, 2, 3)), rtol=1e-9)
    np.testing.assert_allclose(stats["std"][:, 0, 0], decoded.std(axis=(0, 2, 3)), rtol=1e-9)
    np.testing.assert_array_equal(stats["min"][:, 0, 0], decoded.min(axis=(0, 2, 3)))
    np.testing.assert_array_equal(stats["max"][:, 0, 0], decoded.max(axis=(0, 2, 3)))
    per_channel = decoded.transpose(1, 0, 2, 3).reshape(4, -1)
    np.testing.assert_array_equal(
        stats["q50"][:, 0, 0], np.quantile(per_channel, 0.5, axis=1, method="inverted_cdf")
    )
    assert list(stats) == ["min", "max", "mean", "std", "count", "q01", "q10", "q50", "q90", "q99"]
