"""``BuildConfig``: everything that defines a dataset build, validated before any work starts."""

from __future__ import annotations

import json
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from lerobot_matt.dataset_builders.dagger import DaggerConfig
from lerobot_matt.dataset_builders.features import EXPERT_TASKS
from lerobot_matt.dataset_builders.perturbation import PerturbationConfig
from lerobot_matt.dataset_builders.shard import Shard
from lerobot_matt.envs.world import validation as check
from lerobot_matt.envs.world.map_spec import parse_map_spec

PROCEDURAL = "procedural"
SOURCES = ("env", "synthetic")
_REPO_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*/[A-Za-z0-9][A-Za-z0-9._-]*$")
# Fields that change neither the episodes nor their order: a resume or a merge may see other values.
# repo_id and root only name where a build lives (each shard of a --shard build has its own).
NON_RECIPE_FIELDS = ("repo_id", "root", "workers", "resume", "checkpoint_every")


@dataclass(frozen=True)
class BuildConfig:
    """A dataset build.

    Attributes:
        repo_id: ``USER/NAME`` of the dataset (local name and Hub repository). Not part of the recipe:
            it names the dataset, so shards of one build may have their own and a resume may rename it.
        root: local dataset folder (LeRobot ``root``); must not exist yet unless ``resume``.
        maps: map specs (``lerobot_matt.envs.world.map_spec``): ``procedural`` (a fresh plan per
            episode, tight or roomy), another family (``procedural-tight``, ...), a fixed plan
            ``FAMILY:SEED``, or PNG / HouseExpo JSON paths; episodes cycle through them.
        experts: expert names (``frontier``, ``uncertainty``, ``time``); episodes cycle through them.
        episodes: number of episodes (> 0).
        max_steps: episode length in env steps (> 0); an episode may end earlier if the env terminates.
        workers: worker processes generating episodes (>= 1); does not change the episodes.
        seed: root seed; the episode plan and every episode seed derive from it.
        resume: continue an interrupted build in ``root`` (the recipe must match).
        checkpoint_every: episodes between two commits of the dataset files (>= 1).
        source: ``env`` (the tracking env + the experts) or ``synthetic`` (a small stand-in world used
            by tests and benchmarks of the writer alone).
        env_kwargs: extra keyword arguments for ``gymnasium.make`` (JSON-serialisable).
        perturbation: recovery data (DART action noise, near-wall starts); off by default.
        dagger: a trained policy drives and the experts label the states it visits; off by default.
        shard: ``"I/N"`` to build only shard I (0-based) of N of the episode plan
            (``dataset_builders.shard``); None builds every episode. Part of the recipe.
    """

    repo_id: str
    root: Path
    maps: tuple[str, ...]
    experts: tuple[str, ...] = ("frontier", "uncertainty", "time")
    episodes: int = 3
    max_steps: int = 1000
    workers: int = 1
    seed: int = 0
    resume: bool = False
    checkpoint_every: int = 20
    source: str = "env"
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    perturbation: PerturbationConfig = field(default_factory=PerturbationConfig)
    dagger: DaggerConfig = field(default_factory=DaggerConfig)
    shard: str | None = None

    def __post_init__(self) -> None:
        if isinstance(self.dagger, dict):
            object.__setattr__(self, "dagger", DaggerConfig(**self.dagger))
        if not isinstance(self.dagger, DaggerConfig):
            raise ValueError(f"BuildConfig.dagger must be a DaggerConfig, got {self.dagger!r}")
        if self.dagger.active and self.env_kwargs.get("collision_mode") != "block":
            # The policy will touch walls; a freeze or termination would end the states worth labelling.
            raise ValueError(
                "BuildConfig.dagger needs env_kwargs collision_mode='block', got "
                f"{self.env_kwargs.get('collision_mode')!r}"
            )
        if isinstance(self.perturbation, dict):
            object.__setattr__(self, "perturbation", PerturbationConfig(**self.perturbation))
        if not isinstance(self.perturbation, PerturbationConfig):
            raise ValueError(
                f"BuildConfig.perturbation must be a PerturbationConfig, got {self.perturbation!r}"
            )
        if self.perturbation.active and self.env_kwargs.get("collision_mode") != "block":
            # A perturbed step into a wall would end (terminate) or freeze the episode it should teach.
            raise ValueError(
                "BuildConfig.perturbation (recovery data) needs env_kwargs collision_mode='block', got "
                f"{self.env_kwargs.get('collision_mode')!r}"
            )
        object.__setattr__(self, "root", Path(self.root))
        object.__setattr__(self, "maps", tuple(str(m) for m in self.maps))
        object.__setattr__(self, "experts", tuple(self.experts))
        if not isinstance(self.repo_id, str) or not _REPO_ID.match(self.repo_id):
            raise ValueError(f"BuildConfig.repo_id must look like 'USER/NAME', got {self.repo_id!r}")
        if not self.experts:
            raise ValueError("BuildConfig.experts must name at least one expert, got ()")
        for name in self.experts:
            if name not in EXPERT_TASKS:
                raise ValueError(
                    f"BuildConfig.experts: unknown expert {name!r}; choose from {sorted(EXPERT_TASKS)}"
                )
        if len(set(self.experts)) != len(self.experts):
            raise ValueError(f"BuildConfig.experts must not repeat a name, got {self.experts!r}")
        if not self.maps:
            raise ValueError("BuildConfig.maps must hold at least one map spec, got ()")
        for spec in self.maps:
            _check_map(spec)
        check.each_field(self, check.positive_int, "episodes", "max_steps", "workers", "checkpoint_every")
        check.int_at_least("BuildConfig", "seed", self.seed, 0)
        check.one_of("BuildConfig", "source", self.source, SOURCES)
        if self.shard is not None:
            try:
                shard = Shard.parse(self.shard)
            except ValueError as exc:
                raise ValueError(f"BuildConfig.shard: {exc}") from None
            if shard.count > self.episodes:
                # An empty shard would be a dataset without episodes, which LeRobot cannot load.
                raise ValueError(
                    f"BuildConfig.shard {self.shard!r}: {shard.count} shards need at least {shard.count} "
                    f"episodes, got episodes={self.episodes}"
                )
            object.__setattr__(self, "shard", str(shard))
        try:
            json.dumps(self.env_kwargs, sort_keys=True)
        except TypeError as exc:
            raise ValueError(
                f"BuildConfig.env_kwargs must be JSON-serialisable, got {self.env_kwargs!r}"
            ) from exc

    @property
    def procedural(self) -> bool:
        return self.maps == (PROCEDURAL,)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form of the whole config (stored in ``meta/`` and the dataset card)."""
        data = asdict(self)
        data["root"] = str(self.root)
        data["maps"] = list(self.maps)
        data["experts"] = list(self.experts)
        return data

    def recipe(self) -> dict[str, Any]:
        """The fields that determine the episodes; a resume must match them exactly."""
        data = self.to_dict()
        for name in NON_RECIPE_FIELDS:
            data.pop(name)
        if not self.dagger.active:
            data.pop("dagger")  # builds from before DAgger existed resume with the same recipe
        # Map files are identified by their resolved path; the content hash is in the provenance.
        data["maps"] = [m if parse_map_spec(m).path is None else str(Path(m).resolve()) for m in self.maps]
        return data

    @staticmethod
    def comparable_recipe(recorded: dict[str, Any]) -> dict[str, Any]:
        """A recipe read from a dataset, comparable with :meth:`recipe`: builds made before ``repo_id``
        left the recipe recorded it there."""
        return {k: v for k, v in recorded.items() if k not in NON_RECIPE_FIELDS}

    @classmethod
    def from_dict(cls, data: dict[str, Any], **overrides: Any) -> BuildConfig:
        """Inverse of :meth:`to_dict` (used to rebuild a dataset from its provenance)."""
        merged = {**data, **overrides}
        merged["maps"] = tuple(merged["maps"])
        merged["experts"] = tuple(merged["experts"])
        return cls(**merged)


def _check_map(spec: str) -> None:
    try:
        parse_map_spec(spec)
    except ValueError as exc:
        raise ValueError(f"BuildConfig.maps: {exc}") from None
