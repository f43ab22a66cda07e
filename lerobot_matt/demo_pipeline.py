"""The whole pipeline of ``make demo`` on embedded defaults (procedural maps, nothing downloaded).

Stages, each the command a user would type (printed before it runs):

1. one env episode with a rendered frame (``lerobot_matt.demo.run_demo``);
2. ``lerobot-matt build-dataset``: the three experts on procedural floor plans;
3. ``lerobot-train --config_path=<cpu preset>``: ``matt_diff`` for a few hundred steps;
4. ``lerobot-eval --env.type=matt_tracking``: LeRobot's own evaluation (videos, ``eval_info.json``
   with ``pc_success``, and the per-episode metrics in ``episode_metrics.jsonl``);
5. ``lerobot-matt evaluate``: the paper's metrics on a held-out procedural map (a generator seed the
   dataset never used), against the frontier expert and a stationary agent.

``lerobot_matt.demo`` then writes ``index.html`` from what stages 4 and 5 wrote
(``lerobot_matt.demo_report``).

Sized to finish within 20 minutes on 2 CPU cores. A stage that fails stops the demo with its exit code
and the command that failed; finished stages are not redone when their outputs exist (``--fresh`` to
start over).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from lerobot_matt.policies.matt_diff.presets import preset_path
from lerobot_matt.pretrained import SHIPPED_MATT_DIFF

# Procedural maps of the demo dataset come from generator seeds drawn by the builder from --seed; the
# evaluation map uses a fixed seed far outside that range so it is held out.
HELD_OUT_MAP = "procedural:900001"


@dataclass(frozen=True)
class DemoConfig:
    """Sizes of the demo pipeline.

    Attributes:
        out: output folder (everything the demo writes goes below it).
        episodes: expert episodes in the demo dataset (spread over the three experts).
        episode_steps: steps per expert episode.
        train_steps: ``lerobot-train`` steps of the ``cpu`` preset.
        eval_episodes: episodes of both evaluations.
        eval_steps: steps per evaluation episode.
        seed: root seed of the dataset build and of training.
    """

    out: Path = Path("outputs/demo")
    episodes: int = 6
    episode_steps: int = 300
    train_steps: int = 300
    eval_episodes: int = 2
    eval_steps: int = 300
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("episodes", "episode_steps", "train_steps", "eval_episodes", "eval_steps"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"DemoConfig.{name} must be a positive int, got {value!r}")


@dataclass(frozen=True)
class PipelineOutputs:
    """Where the stages wrote. The report reads every ``lerobot-eval`` run and every evaluation listed
    here, so a stage added to the pipeline only has to append its output file."""

    dataset: Path
    checkpoint: Path
    lerobot_evals: list[Path] = field(default_factory=list)  # eval_info.json of each lerobot-eval run
    evaluations: list[Path] = field(default_factory=list)  # results.json of each lerobot-matt evaluate


def _bin(name: str) -> str:
    # The console scripts live next to the interpreter running the demo (the project's .venv).
    candidate = Path(sys.executable).with_name(name)
    return str(candidate) if candidate.exists() else name


def _run(stage: str, cmd: list[str]) -> None:
    print(f"\n=== {stage}\n$ {' '.join(cmd)}", flush=True)
    t0 = time.perf_counter()
    result = subprocess.run(cmd, check=False)
    if result.returncode != 0:
        raise SystemExit(f"demo stage '{stage}' failed with exit code {result.returncode}: {' '.join(cmd)}")
    print(f"=== {stage}: done in {time.perf_counter() - t0:.0f} s", flush=True)


def _lerobot_eval(cfg: DemoConfig, stage: str, policy: Path, out: Path) -> None:
    """``lerobot-eval`` of ``policy`` on the held-out plan into ``out`` (skipped when it is there)."""
    if (out / "eval_info.json").exists():
        return
    shutil.rmtree(out, ignore_errors=True)
    _run(
        stage,
        [
            _bin("lerobot-eval"),
            f"--policy.path={policy}",
            "--env.type=matt_tracking",
            f'--env.env_kwargs={{"map": "{HELD_OUT_MAP}"}}',
            f"--env.episode_length={cfg.eval_steps}",
            f"--eval.n_episodes={cfg.eval_episodes}",
            f"--eval.batch_size={cfg.eval_episodes}",
            "--policy.device=cpu",
            f"--env.episode_metrics_path={out / 'episode_metrics.jsonl'}",
            f"--output_dir={out}",
        ],
    )


def run_pipeline(cfg: DemoConfig, fresh: bool = False) -> PipelineOutputs:
    """Run stages 2-5 (stage 1 is ``run_demo``) and return where their outputs are."""
    out = cfg.out.resolve()
    dataset, train, lerobot_eval, matt_eval = (
        out / "dataset",
        out / "train",
        out / "lerobot_eval",
        out / "evaluate",
    )
    if fresh:
        for path in (dataset, train, lerobot_eval, matt_eval, cfg.out / "lerobot_eval_shipped"):
            shutil.rmtree(path, ignore_errors=True)
    repo_id = "local/matt_demo"
    if not (dataset / "meta" / "info.json").exists():
        shutil.rmtree(dataset, ignore_errors=True)
        _run(
            "build the expert dataset",
            [
                _bin("lerobot-matt"),
                "build-dataset",
                f"--repo-id={repo_id}",
                f"--root={dataset}",
                "--maps",
                "procedural",
                "--experts=frontier,uncertainty,time",
                f"--episodes={cfg.episodes}",
                f"--max-steps={cfg.episode_steps}",
                "--workers=2",
                f"--seed={cfg.seed}",
                "--recovery",
                '--env-kwargs={"collision_mode": "block"}',
            ],
        )
    checkpoint = train / "checkpoints" / "last" / "pretrained_model"
    if not checkpoint.exists():
        shutil.rmtree(train, ignore_errors=True)
        _run(
            "train matt_diff (cpu preset) with lerobot-train",
            [
                _bin("lerobot-train"),
                f"--config_path={preset_path('cpu')}",
                f"--dataset.repo_id={repo_id}",
                f"--dataset.root={dataset}",
                f"--steps={cfg.train_steps}",
                "--batch_size=16",
                "--num_workers=1",
                f"--save_freq={cfg.train_steps}",
                f"--seed={cfg.seed}",
                f"--output_dir={train}",
            ],
        )
    _lerobot_eval(cfg, "evaluate with lerobot-eval", checkpoint, lerobot_eval)
    # The model this repository ships, evaluated next to the one the demo trains (a trained agent within
    # the demo's time).
    shipped = SHIPPED_MATT_DIFF if (SHIPPED_MATT_DIFF / "config.json").is_file() else None
    lerobot_evals = [lerobot_eval / "eval_info.json"]
    if shipped is not None:
        shipped_eval = cfg.out / "lerobot_eval_shipped"
        lerobot_evals.append(shipped_eval / "eval_info.json")
        _lerobot_eval(
            cfg,
            "evaluate the shipped model pretrained/matt_diff_cpu with lerobot-eval",
            shipped,
            shipped_eval,
        )
    methods = f"matt_diff={checkpoint},matt_diff_safe={checkpoint}"
    if shipped is not None:
        methods += f",matt_diff@shipped={shipped},matt_diff_safe@shipped={shipped}"
    if not (matt_eval / "results.md").exists():
        _run(
            "evaluate with lerobot-matt evaluate (held-out procedural map)",
            [
                _bin("lerobot-matt"),
                "evaluate",
                f"--map={HELD_OUT_MAP}",
                f"--episodes={cfg.eval_episodes}",
                f"--seeds=0-{cfg.eval_episodes - 1}",
                f"--methods={methods},frontier,stationary",
                "--protocol=paper",
                f"--max-steps={cfg.eval_steps}",
                "--workers=2",
                f"--out={matt_eval}",
            ],
        )
    return PipelineOutputs(
        dataset=dataset,
        checkpoint=checkpoint,
        lerobot_evals=lerobot_evals,
        evaluations=[matt_eval / "results.json"],
    )
