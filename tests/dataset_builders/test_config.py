from pathlib import Path

import pytest

from lerobot_matt.dataset_builders.config import BuildConfig


def _cfg(tmp_path: Path, **kw: object) -> BuildConfig:
    fields: dict = {"repo_id": "u/n", "root": tmp_path / "r", "maps": ("procedural",), "episodes": 1}
    fields.update(kw)
    return BuildConfig(**fields)


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"experts": ("frontier", "greedy")}, "experts"),
        ({"experts": ()}, "experts"),
        ({"experts": ("time", "time")}, "experts"),
        ({"episodes": 0}, "episodes"),
        ({"max_steps": -3}, "max_steps"),
        ({"workers": 0}, "workers"),
        ({"seed": -1}, "seed"),
        ({"repo_id": "no-slash"}, "repo_id"),
        ({"maps": ()}, "maps"),
        ({"maps": ("missing_map.png",)}, "maps"),
        ({"maps": ("plan.bmp",)}, "maps"),
        ({"source": "video"}, "source"),
        ({"env_kwargs": {"x": object()}}, "env_kwargs"),
        ({"checkpoint_every": 0}, "checkpoint_every"),
    ],
)
def test_invalid_fields_are_named(tmp_path: Path, overrides: dict, field: str) -> None:
    with pytest.raises(ValueError, match=rf"BuildConfig\.{field}"):
        _cfg(tmp_path, **overrides)


def test_missing_map_names_the_path(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"nope\.png"):
        _cfg(tmp_path, maps=(str(tmp_path / "nope.png"),))


def test_procedural_cannot_be_mixed_with_files(tmp_path: Path) -> None:
    png = tmp_path / "m.png"
    png.write_bytes(b"")
    with pytest.raises(ValueError, match="procedural"):
        _cfg(tmp_path, maps=("procedural", str(png)))


def test_recipe_ignores_layout_fields_and_round_trips(tmp_path: Path) -> None:
    a = _cfg(tmp_path, workers=1, checkpoint_every=3)
    b = _cfg(tmp_path, workers=2, checkpoint_every=5, resume=True, root=tmp_path / "other")
    assert a.recipe() == b.recipe()
    assert _cfg(tmp_path, seed=1).recipe() != a.recipe()
    assert BuildConfig.from_dict(a.to_dict()) == a
