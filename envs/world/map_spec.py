"""The one grammar of map specs, shared by the env, every CLI and the dataset builder.

    SPEC   := PATH.png | PATH.json | FAMILY | FAMILY:SEED
    FAMILY := procedural | procedural-roomy | procedural-tight | procedural-maze

A ``.png`` is a grey-level occupancy image, a ``.json`` a HouseExpo plan. ``FAMILY:SEED`` (SEED an int
>= 0) is one fixed generated plan; a bare ``FAMILY`` asks for a new plan per episode, drawn from the
episode's seed. ``procedural:SEED`` is exactly the plan that ``procedural`` draws with that seed.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from lerobot_matt.envs.world.plan_families import FAMILIES

MAP_FILE_SUFFIXES = (".png", ".json")
GRAMMAR = "a .png / .json path, " + " | ".join(f"{f}[:SEED]" for f in FAMILIES)
_PROCEDURAL = re.compile(r"^(procedural(?:-[a-z]+)?)(?::(.*))?$")


@dataclass(frozen=True)
class MapSpec:
    """A parsed map spec.

    Attributes:
        text: the spec as given.
        path: the map file (``.png`` / ``.json`` specs), else None.
        family: the floor-plan family (procedural specs), else None.
        seed: the plan's seed (``FAMILY:SEED``), else None.
    """

    text: str
    path: Path | None = None
    family: str | None = None
    seed: int | None = None

    @property
    def per_episode(self) -> bool:
        """A bare family: a new plan every episode (not one fixed map)."""
        return self.family is not None and self.seed is None

    def with_seed(self, seed: int) -> MapSpec:
        """The fixed plan ``FAMILY:seed`` of this family."""
        if self.family is None:
            raise ValueError(f"map spec {self.text!r} is a file, it has no seed")
        return MapSpec(text=f"{self.family}:{seed}", family=self.family, seed=seed)


def parse_map_spec(spec: object, check_file: bool = True) -> MapSpec:
    """Parse ``spec`` (see the module docstring); raises ``ValueError`` naming the spec and the grammar.

    ``check_file``: a ``.png`` / ``.json`` spec must name an existing file.
    """
    if not isinstance(spec, str) or not spec.strip():
        raise ValueError(f"map spec must be {GRAMMAR}; got {spec!r}")
    if Path(spec).suffix.lower() in MAP_FILE_SUFFIXES:
        path = Path(spec)
        if check_file and not path.is_file():
            raise ValueError(f"map file {spec!r} does not exist or is not a file")
        return MapSpec(text=spec, path=path)
    m = _PROCEDURAL.match(spec)
    if m is None or m.group(1) not in FAMILIES:
        raise ValueError(f"map spec must be {GRAMMAR}; got {spec!r}")
    family, seed_text = m.group(1), m.group(2)
    if seed_text is None:
        return MapSpec(text=spec, family=family)
    if not seed_text.isdigit():
        raise ValueError(f"map spec {spec!r}: SEED must be an int >= 0 (grammar: {GRAMMAR})")
    return MapSpec(text=spec, family=family, seed=int(seed_text))
