from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lerobot_matt.envs.world import load_map
from lerobot_matt.envs.world.loaders import load_png, save_png
from lerobot_matt.envs.world.map_spec import GRAMMAR, MapSpec, parse_map_spec
from lerobot_matt.envs.world.plan_families import FAMILIES


@pytest.mark.parametrize(
    ("spec", "family", "seed"),
    [
        ("procedural", "procedural", None),
        ("procedural:7", "procedural", 7),
        ("procedural-tight", "procedural-tight", None),
        ("procedural-tight:900001", "procedural-tight", 900001),
        ("procedural-maze:0", "procedural-maze", 0),
        ("procedural-roomy:12", "procedural-roomy", 12),
    ],
)
def test_procedural_specs(spec: str, family: str, seed: int | None) -> None:
    ms = parse_map_spec(spec)
    assert ms == MapSpec(text=spec, family=family, seed=seed)
    assert ms.per_episode == (seed is None)
    assert ms.with_seed(3).text == f"{family}:3"


def test_file_specs(tmp_path: Path) -> None:
    png = tmp_path / "a:b.PNG"  # a colon in a file name is still a file
    png.write_bytes(b"")
    assert parse_map_spec(str(png)).path == png
    assert parse_map_spec("missing.json", check_file=False).path == Path("missing.json")
    with pytest.raises(ValueError, match=r"missing\.json"):
        parse_map_spec("missing.json")
    with pytest.raises(ValueError, match="is a file"):
        parse_map_spec(str(png)).with_seed(1)


@pytest.mark.parametrize(
    "spec",
    ["", " ", "map.bmp", "procedural:x", "procedural:-1", "procedural:", "procedural-huge", "Procedural", 7],
)
def test_bad_specs_name_the_spec_and_the_grammar(spec: object) -> None:
    with pytest.raises(ValueError, match="spec") as info:
        parse_map_spec(spec)
    assert repr(spec) in str(info.value) or GRAMMAR in str(info.value)


def test_grammar_lists_every_family() -> None:
    for family in FAMILIES:
        assert f"{family}[:SEED]" in GRAMMAR


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_bare_family_draws_a_fixed_plan_named_by_its_seed(family: str) -> None:
    occ = load_map(family, rng=np.random.default_rng(5))
    ms = parse_map_spec(occ.name)
    assert ms.family == family and ms.seed is not None
    np.testing.assert_array_equal(load_map(occ.name).free, occ.free)
    with pytest.raises(ValueError, match=f"needs an rng.*'{family}:SEED'"):
        load_map(family)


def test_png_export_round_trips(tmp_path: Path) -> None:
    occ = load_map("procedural-tight:4")
    path = save_png(occ, tmp_path / "plans" / "tight_4.png")
    back = load_png(path)
    np.testing.assert_array_equal(back.free, occ.free)
    assert back.name == "tight_4"
