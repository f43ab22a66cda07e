"""The evaluator end to end on a tiny procedural map: stationary + frontier, 2 short episodes."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import torch
from PIL import Image

from lerobot_matt.evaluation.config import EvaluateConfig, parse_methods
from lerobot_matt.evaluation.runner import evaluate, plan_tasks, snapshot_steps


def _config(map_path: Path, out: Path, workers: int = 1) -> EvaluateConfig:
    return EvaluateConfig(
        map_spec=str(map_path),
        methods=parse_methods("stationary,frontier,never_detect"),
        seeds=(3, 4),
        protocol="reference",
        max_steps=40,
        workers=workers,
        out_dir=out,
        n_snapshots=2,
        progress=False,
    )


def test_snapshot_steps_and_task_plan(tmp_path: Path) -> None:
    assert snapshot_steps(1000, 4) == (250, 500, 750, 1000)
    cfg = _config(tmp_path / "m.png", tmp_path)
    tasks = plan_tasks(cfg)
    assert [(t.spec.kind, t.seed) for t in tasks[:3]] == [
        ("stationary", 3),
        ("frontier", 3),
        ("never_detect", 3),
    ]
    assert all(bool(t.snapshot_steps) == (t.episode == 0) for t in tasks)


def _check_outputs(out: Path) -> dict[str, object]:
    for name in ("results.md", "results.csv", "episodes.csv", "results.json"):
        assert (out / name).is_file(), name
    for name in ("nll_over_time.png", "trajectories.png"):
        with Image.open(out / name) as img:
            assert img.format == "PNG" and img.size[0] > 300
    payload = json.loads((out / "results.json").read_text())
    return payload


def test_evaluate_tiny_map_end_to_end(make_tiny_map: Callable[[int], Path], tmp_path: Path) -> None:
    out = evaluate(_config(make_tiny_map(1), tmp_path / "eval"))
    payload = _check_outputs(tmp_path / "eval")
    by_method = {s.method: s for s in out.summaries}
    assert list(by_method) == ["stationary", "frontier", "never_detect"]
    for s in out.summaries:
        assert s.n_episodes == 2 and s.seeds == (3, 4)
    # Same episodes for every method: the same targets, hence the same N in the reference table.
    assert len({s.reference_table["rmse"].n for s in out.summaries}) == 1
    assert by_method["stationary"].behaviour["path_length"].mean == 0.0
    assert by_method["frontier"].behaviour["path_length"].mean > 50.0
    assert (
        by_method["frontier"].behaviour["explored_fraction"].mean
        > by_method["stationary"].behaviour["explored_fraction"].mean
    )
    never = by_method["never_detect"]
    assert never.behaviour["detected_fraction"].mean == 0.0 and never.targets_ever_detected == 0
    # The prior-only row has a constant per-target entropy: the Kalman prior is the same for every target.
    assert never.reference_table["entropy"].std == pytest.approx(0.0, abs=1e-9)
    episodes = [r for r in out.episodes if r.episode == 0]
    assert all(len(r.snapshots) == 2 for r in episodes)
    assert all(r.nll_paper.shape == (41,) for r in out.episodes)
    methods = payload["methods"]
    assert isinstance(methods, list) and methods[0]["n_episodes"] == 2
    md = (tmp_path / "eval" / "results.md").read_text()
    assert "| frontier |" in md and "never_detect" in md
    # The kernel set is part of what a closed-loop figure depends on: recorded and shown.
    capability = torch.backends.cpu.get_cpu_capability()
    assert payload["meta"]["compute"]["aten_cpu_capability"] == capability
    assert f"ATen kernels `{capability}`" in md.splitlines()[2]


@pytest.mark.slow
def test_parallel_workers_give_identical_results(
    make_tiny_map: Callable[[int], Path], tmp_path: Path
) -> None:
    map_path = make_tiny_map(2)
    serial = evaluate(_config(map_path, tmp_path / "serial", workers=1))
    parallel = evaluate(_config(map_path, tmp_path / "parallel", workers=2))
    _check_outputs(tmp_path / "parallel")
    key = sorted
    for a, b in zip(
        key(serial.episodes, key=lambda r: (r.method, r.episode)),
        key(parallel.episodes, key=lambda r: (r.method, r.episode)),
        strict=True,
    ):
        assert (a.method, a.seed) == (b.method, b.seed)
        np.testing.assert_array_equal(a.nll_paper, b.nll_paper)
        np.testing.assert_array_equal(a.pose, b.pose)


class _Explodes:
    def reset(self, seed: int) -> None:
        del seed

    def act(self, obs: dict[str, np.ndarray], env: object) -> np.ndarray:
        raise RuntimeError("boom")


def _build_explodes(spec: object, device: str) -> _Explodes:
    return _Explodes()


def test_plugged_in_method_kind_runs_and_its_failure_names_it(
    make_tiny_map: Callable[[int], Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from lerobot_matt.evaluation import methods

    monkeypatch.setattr(methods, "_REGISTRY", dict(methods._REGISTRY))
    methods.register_method_kind(
        methods.MethodKind("explodes", needs_checkpoint=False, build=_build_explodes)
    )
    with pytest.raises(ValueError, match="already registered"):
        methods.register_method_kind(
            methods.MethodKind("explodes", needs_checkpoint=False, build=_build_explodes)
        )
    cfg = EvaluateConfig(
        map_spec=str(make_tiny_map(1)),
        methods=parse_methods("stationary,explodes"),
        seeds=(9,),
        max_steps=5,
        out_dir=tmp_path / "eval",
        progress=False,
    )
    with pytest.raises(RuntimeError, match=r"method 'explodes', seed 9 failed: RuntimeError\('boom'\)"):
        evaluate(cfg)


class _RandomWalk:
    """A method whose moves come only from the seed it is reset with, drawn as a torch policy draws."""

    def reset(self, seed: int) -> None:
        import torch

        self.gen = torch.Generator().manual_seed(seed)

    def act(self, obs: dict[str, np.ndarray], env: object) -> np.ndarray:
        import torch

        return (torch.rand(2, generator=self.gen) * 2 - 1).numpy()


def _build_random_walk(spec: object, device: str) -> _RandomWalk:
    return _RandomWalk()


def test_sampling_seed_redraws_the_method_on_the_same_episodes(
    make_tiny_map: Callable[[int], Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from lerobot_matt.evaluation import methods
    from lerobot_matt.evaluation.evaluation_episode import method_seed

    assert method_seed(7, 0) == 7
    seeds = {method_seed(s, k) for s in range(50) for k in range(4)}
    assert len(seeds) == 200 and max(seeds) < 2**32  # torch keeps 32 bits of a seed
    monkeypatch.setattr(methods, "_REGISTRY", dict(methods._REGISTRY))
    methods.register_method_kind(methods.MethodKind("walk", needs_checkpoint=False, build=_build_random_walk))

    def run(sampling_seed: int, name: str) -> list[np.ndarray]:
        cfg = EvaluateConfig(
            map_spec=str(make_tiny_map(1)),
            methods=parse_methods("walk"),
            seeds=(3, 4),
            max_steps=10,
            out_dir=tmp_path / name,
            progress=False,
            sampling_seed=sampling_seed,
        )
        out = evaluate(cfg)
        assert (
            json.loads((tmp_path / name / "results.json").read_text())["meta"]["sampling_seed"]
            == sampling_seed
        )
        return [r.pose for r in sorted(out.episodes, key=lambda r: r.episode)]

    base, again, other = run(0, "a"), run(0, "b"), run(1, "c")
    for a, b, c in zip(base, again, other, strict=True):
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(a[0], c[0])  # the same spawn: the episode is unchanged
        assert not np.array_equal(a, c)
    with pytest.raises(ValueError, match="sampling_seed"):
        EvaluateConfig(map_spec="x.png", methods=parse_methods("walk"), seeds=(1,), sampling_seed=-1)
