"""Configuration of ``lerobot-matt evaluate``: which methods, which episodes, which protocol."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from lerobot_matt.envs.presets import REFERENCE_EPISODE_STEPS
from lerobot_matt.envs.world import validation as check
from lerobot_matt.envs.world.map_spec import parse_map_spec

Protocol = Literal["reference", "paper"]
PROTOCOLS: tuple[str, ...] = ("reference", "paper")


class EvaluationInputError(ValueError):
    """Bad evaluator input (unknown method, missing or mismatched checkpoint, unloadable map, ...)."""


@dataclass(frozen=True)
class MethodSpec:
    """One row of the comparison: a registered method kind and, for learned kinds, its checkpoint.

    Attributes:
        kind: the registry name (``matt_diff``, ``bc``, ``dqn``, ``frontier``, ``stationary``, ...).
        checkpoint: a LeRobot ``pretrained_model`` directory or an SB3 ``.zip`` (learned kinds only).
        tag: tells two rows of one kind apart (``matt_diff_safe@4k=CKPT``: label ``matt_diff_safe@4k``).
    """

    kind: str
    checkpoint: Path | None = None
    tag: str | None = None

    def __post_init__(self) -> None:
        if not re.fullmatch(r"[a-z][a-z0-9_]*", self.kind):
            raise EvaluationInputError(f"MethodSpec.kind must be a lower-case identifier, got {self.kind!r}")
        if self.tag is not None and not re.fullmatch(r"[A-Za-z0-9_.-]+", self.tag):
            raise EvaluationInputError(
                f"MethodSpec.tag must be letters, digits, '_', '.', '-'; got {self.tag!r}"
            )

    @property
    def label(self) -> str:
        return self.kind if self.tag is None else f"{self.kind}@{self.tag}"


@dataclass(frozen=True)
class EvaluateConfig:
    """Everything ``lerobot-matt evaluate`` needs.

    Attributes:
        map_spec: one fixed map: a ``.png`` / ``.json`` path or ``FAMILY:SEED`` (``map_spec`` grammar).
        methods: the rows, in the order they are reported.
        seeds: one episode per seed; every method sees the same spawns and target trajectories.
        protocol: ``reference`` (the released code's evaluation: collision freeze, momentum 0.5, no
            measurement noise, fixed target sigmas) or ``paper`` (the paper's text).
        max_steps: env steps per episode (the spawn state is recorded too, so T = max_steps + 1).
        workers: parallel worker processes (1 = run in this process).
        out_dir: where results.{md,csv,json} and the plots go.
        plot_episode: index into ``seeds`` of the episode drawn in the figures.
        n_snapshots: trajectory snapshots per method in the trajectory figure.
        device: torch device of the learned policies.
        progress: show a progress bar.
        sampling_seed: the methods' own randomness (diffusion noise, the experts' planners); the env's
            episodes stay those of ``seeds``. 0 is the documented runs' seeding; another value draws new
            samples on the same episodes, which measures the spread a result owes to sampling.
    """

    map_spec: str
    methods: tuple[MethodSpec, ...]
    seeds: tuple[int, ...]
    protocol: Protocol = "reference"
    max_steps: int = REFERENCE_EPISODE_STEPS
    workers: int = 1
    out_dir: Path = field(default_factory=lambda: Path("outputs/evaluate"))
    plot_episode: int = 0
    n_snapshots: int = 4
    device: str = "cpu"
    progress: bool = True
    sampling_seed: int = 0

    def __post_init__(self) -> None:
        try:
            # The grammar only; whether the map loads (and is one fixed map) is the env factory's check.
            parse_map_spec(self.map_spec, check_file=False)
        except ValueError as exc:
            raise EvaluationInputError(f"EvaluateConfig.map_spec: {exc}") from None
        if not self.methods:
            raise EvaluationInputError("EvaluateConfig.methods must name at least one method")
        labels = [m.label for m in self.methods]
        duplicates = sorted({x for x in labels if labels.count(x) > 1})
        if duplicates:
            raise EvaluationInputError(f"EvaluateConfig.methods lists {duplicates} more than once")
        if not self.seeds:
            raise EvaluationInputError("EvaluateConfig.seeds must hold at least one seed")
        if len(set(self.seeds)) != len(self.seeds):
            raise EvaluationInputError(f"EvaluateConfig.seeds has duplicates: {self.seeds}")
        if any(s < 0 for s in self.seeds):
            raise EvaluationInputError(f"EvaluateConfig.seeds must be >= 0, got {self.seeds}")
        try:
            check.one_of("EvaluateConfig", "protocol", self.protocol, PROTOCOLS)
            check.each_field(self, check.positive_int, "max_steps", "workers", "n_snapshots")
            check.int_at_least("EvaluateConfig", "sampling_seed", self.sampling_seed, 0, at_most=2**31 - 1)
        except ValueError as exc:
            raise EvaluationInputError(str(exc)) from None
        if not 0 <= self.plot_episode < len(self.seeds):
            raise EvaluationInputError(
                f"EvaluateConfig.plot_episode must index the {len(self.seeds)} seeds, "
                f"got {self.plot_episode!r}"
            )


def parse_seeds(text: str) -> tuple[int, ...]:
    """``"57-76"`` -> 57..76 inclusive; ``"1,5,9"`` -> those; ranges and lists can be mixed."""
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        match = re.fullmatch(r"(\d+)(?:-(\d+))?", part)
        if match is None:
            raise EvaluationInputError(f"--seeds: cannot parse {part!r} (use e.g. 57-76 or 1,2,3)")
        lo = int(match.group(1))
        hi = int(match.group(2)) if match.group(2) is not None else lo
        if hi < lo:
            raise EvaluationInputError(f"--seeds: empty range {part!r}")
        seeds.extend(range(lo, hi + 1))
    return tuple(seeds)


def parse_methods(text: str) -> tuple[MethodSpec, ...]:
    """``"matt_diff=CKPT,matt_diff@short=CKPT2,frontier"`` -> method specs (checkpoint after ``=``, an
    optional ``@TAG`` names a second row of the same kind)."""
    specs: list[MethodSpec] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        kind, sep, path = part.partition("=")
        if sep and not path:
            raise EvaluationInputError(f"--methods: {kind!r} has '=' but no checkpoint path")
        try:
            name, _, tag = kind.strip().partition("@")
            specs.append(
                MethodSpec(kind=name, checkpoint=Path(path).expanduser() if path else None, tag=tag or None)
            )
        except EvaluationInputError as exc:
            raise EvaluationInputError(f"--methods: bad method name {kind!r} ({exc})") from exc
    if not specs:
        raise EvaluationInputError("--methods must name at least one method")
    return tuple(specs)
