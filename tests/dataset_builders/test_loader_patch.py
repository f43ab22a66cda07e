from collections.abc import Callable

import pytest
import torch
from lerobot.datasets.dataset_reader import DatasetReader
from lerobot.utils.constants import ACTION

import lerobot_matt  # noqa: F401  (importing the plugin must activate the patch)
from lerobot_matt.compat import loader_patch
from lerobot_matt.dataset_builders.config import BuildConfig
from lerobot_matt.dataset_builders.features import OBS_EGO_MAP, OBS_TARGET_MASK, OBS_TARGETS
from lerobot_matt.dataset_builders.sampling import training_delta_timestamps

from .conftest import load


def test_training_deltas_match_the_diffusion_config() -> None:
    from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig

    cfg = DiffusionConfig(n_obs_steps=6, horizon=16, n_action_steps=4)
    deltas = training_delta_timestamps()
    assert deltas[ACTION] == [i / 10 for i in cfg.action_delta_indices]
    assert deltas[OBS_EGO_MAP] == [i / 10 for i in cfg.observation_delta_indices]
    assert set(deltas) == {"observation.state", OBS_TARGETS, OBS_TARGET_MASK, OBS_EGO_MAP, ACTION}


def _items(root, indices, **kwargs) -> list[dict]:
    ds = load(root, delta_timestamps=training_delta_timestamps(), **kwargs)
    return [ds[i] for i in indices]


def _assert_identical(a: dict, b: dict) -> None:
    assert list(a) == list(b)
    for key in a:
        if isinstance(a[key], torch.Tensor):
            assert a[key].dtype == b[key].dtype and a[key].shape == b[key].shape, key
            assert torch.equal(a[key], b[key]), key
        else:
            assert a[key] == b[key], key


def test_patch_is_active_after_importing_the_plugin() -> None:
    assert loader_patch.is_installed()
    assert DatasetReader._query_hf_dataset is loader_patch.fast_query_hf_dataset


@pytest.mark.parametrize("episodes", [None, [1, 3]])
def test_patched_samples_are_bit_identical_to_lerobot(built: Callable[..., BuildConfig], episodes) -> None:
    config = built(episodes=4, max_steps=20)
    n = 40 if episodes else 80
    indices = [0, 3, 19, 20, n - 1]  # episode starts/ends exercise the padding and clamping
    try:
        loader_patch.remove()
        expected = _items(config.root, indices, episodes=episodes)
    finally:
        loader_patch.apply()
    got = _items(config.root, indices, episodes=episodes)
    for a, b in zip(expected, got, strict=True):
        _assert_identical(a, b)
    assert got[0][OBS_EGO_MAP].shape == (6, 4, 128, 128)
    assert got[0][f"{OBS_EGO_MAP}_is_pad"].tolist() == [True] * 5 + [False]
    assert got[0][ACTION].shape == (16, 2)


def test_samples_without_delta_timestamps_are_unchanged(built: Callable[..., BuildConfig]) -> None:
    config = built(episodes=2, max_steps=5)
    try:
        loader_patch.remove()
        ds = load(config.root)
        expected = [ds[i] for i in range(len(ds))]
    finally:
        loader_patch.apply()
    ds = load(config.root)
    for i, item in enumerate(expected):
        _assert_identical(item, ds[i])


def test_patched_tensors_are_writable_copies(built: Callable[..., BuildConfig]) -> None:
    config = built(episodes=1, max_steps=8)
    ds = load(config.root, delta_timestamps=training_delta_timestamps())
    first = ds[7]
    first[ACTION].add_(1.0)  # must not touch the dataset's (memory-mapped) buffers
    first["observation.state"].zero_()
    again = ds[7]
    assert not torch.equal(first[ACTION], again[ACTION])
    assert again["observation.state"].abs().sum() > 0


def test_column_names_are_read_once_per_reader_and_not_pickled(
    built: Callable[..., BuildConfig], monkeypatch: pytest.MonkeyPatch
) -> None:
    import pickle

    from datasets.table import Table

    config = built(episodes=1, max_steps=8)
    ds = load(config.root, delta_timestamps=training_delta_timestamps())
    ds[0]  # builds the per-reader caches
    reads = 0
    original = Table.column_names

    def counting(self: Table) -> list[str]:
        nonlocal reads
        reads += 1
        return original.fget(self)  # type: ignore[attr-defined]

    monkeypatch.setattr(Table, "column_names", property(counting))
    for i in range(8):
        ds[i]
    # pyarrow rebuilds the list on every access (0.1 ms): none per sample once the reader is warm.
    assert reads == 0
    state = pickle.loads(pickle.dumps(ds.reader)).__dict__
    assert not [k for k in state if k.startswith("_lerobot_matt_")]


@pytest.mark.slow
def test_patch_reaches_spawned_workers_that_never_import_the_plugin(
    built: Callable[..., BuildConfig], tmp_path
) -> None:
    import pickle
    import subprocess
    import sys

    config = built(episodes=1, max_steps=8)
    ds = load(config.root, delta_timestamps=training_delta_timestamps())
    blob = tmp_path / "dataset.pkl"
    blob.write_bytes(pickle.dumps(ds))
    # What a spawned DataLoader worker does: unpickle the dataset in a fresh interpreter.
    probe = (
        "import pickle, sys; from lerobot.datasets.dataset_reader import DatasetReader; "
        f"ds = pickle.loads(open({str(blob)!r}, 'rb').read()); "
        "print(getattr(DatasetReader._query_hf_dataset, '_lerobot_matt_fast_query', False), len(ds))"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split()[-2:] == ["True", str(len(ds))]
