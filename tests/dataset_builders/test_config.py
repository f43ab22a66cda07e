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


@pytest.mark.parametrize(
    "maps",
    [
        ("procedural:7",),
        ("procedural-tight",),
        ("procedural-tight:3", "procedural-maze", "procedural-roomy:0"),
        ("procedural", "PNG"),
    ],
)
def test_every_map_spec_of_the_grammar_is_accepted(tmp_path: Path, maps: tuple[str, ...]) -> None:
    png = tmp_path / "m.png"
    png.write_bytes(b"")
    maps = tuple(str(png) if m == "PNG" else m for m in maps)
    cfg = _cfg(tmp_path, maps=maps)
    assert cfg.maps == maps
    # Files are identified by their resolved path in the recipe, generated plans by their spec.
    assert [m for m in cfg.recipe()["maps"] if "procedural" in m] == [m for m in maps if "procedural" in m]


@pytest.mark.parametrize("spec", ["procedural:-1", "procedural:x", "procedural-huge", "procedural-tight:"])
def test_bad_procedural_specs_name_the_grammar(tmp_path: Path, spec: str) -> None:
    with pytest.raises(ValueError, match=r"BuildConfig\.maps.*procedural-tight"):
        _cfg(tmp_path, maps=(spec,))


def test_recipe_ignores_layout_fields_and_round_trips(tmp_path: Path) -> None:
    a = _cfg(tmp_path, workers=1, checkpoint_every=3)
    b = _cfg(tmp_path, workers=2, checkpoint_every=5, resume=True, root=tmp_path / "other")
    assert a.recipe() == b.recipe()
    assert _cfg(tmp_path, seed=1).recipe() != a.recipe()
    assert BuildConfig.from_dict(a.to_dict()) == a
