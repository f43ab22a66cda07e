import json
from pathlib import Path

import pyarrow.parquet as pq
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_matt.dataset_builders.episode import with_stats
from lerobot_matt.dataset_builders.fast_write import fast_save_episode
from lerobot_matt.dataset_builders.features import dataset_features
from lerobot_matt.dataset_builders.plan import EpisodeSpec
from lerobot_matt.dataset_builders.synthetic import synthetic_episode


def _write(root: Path, fast: bool) -> None:
    features = dataset_features(6)
    ds = LeRobotDataset.create(
        "t/fast", fps=10, features=features, root=root, use_videos=False, video_backend="pyav"
    )
    for i, (expert, task) in enumerate(
        [("frontier", "frontier exploration"), ("time", "time-based hybrid")] * 2
    ):
        spec = EpisodeSpec(i, expert, task, "procedural", 100 + i, 1000 + i, 15 + 3 * i)
        record = with_stats(synthetic_episode(spec, 6), features)
        for t in range(record.length):
            ds.add_frame(record.frame(t))
        if fast:
            fast_save_episode(ds, record.stats)
        else:
            ds.save_episode()
    ds.finalize()


def test_fast_save_episode_writes_the_same_files_as_lerobot(tmp_path: Path) -> None:
    _write(tmp_path / "plain", fast=False)
    _write(tmp_path / "fast", fast=True)
    plain_files = sorted(
        p.relative_to(tmp_path / "plain") for p in (tmp_path / "plain").rglob("*") if p.is_file()
    )
    fast_files = sorted(
        p.relative_to(tmp_path / "fast") for p in (tmp_path / "fast").rglob("*") if p.is_file()
    )
    assert plain_files == fast_files
    for rel in plain_files:
        a, b = tmp_path / "plain" / rel, tmp_path / "fast" / rel
        if rel.suffix == ".parquet":
            ta, tb = pq.read_table(a), pq.read_table(b)
            assert ta.schema.equals(tb.schema, check_metadata=False), rel
            assert ta.equals(tb), rel
        elif rel.suffix == ".json":
            assert json.loads(a.read_text()) == json.loads(b.read_text()), rel
        else:
            assert a.read_bytes() == b.read_bytes(), rel
