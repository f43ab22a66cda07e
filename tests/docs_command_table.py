"""Every command block of the docs, by file and heading, with what makes it small enough to run here.

A block that is not in ``TABLE`` fails ``test_every_command_block_has_an_entry``: a new command in the
docs needs its entry (usually just its sizes). Substitutions change sizes (episodes, steps, seeds,
workers), fill placeholders (``CKPT``, ``$T0``...) and pick one of two alternatives written ``a|b``;
nothing else. Fixtures are copies of shared small builds (``tests/test_docs_commands.py``).
"""

from __future__ import annotations

import shlex

from .docs_runner import Entry
from .policies.conftest import tiny_cli_flags


def _tiny(policy_type: str) -> str:
    return " ".join(shlex.quote(flag) for flag in tiny_cli_flags(policy_type))


# A 2-step training with tiny encoders and no DataLoader processes (LeRobot saves the last step).
TRAIN = "--steps=2 --batch_size=2 --num_workers=0 --log_freq=1"
DIFF = f"{TRAIN} {_tiny('matt_diff')}"
BC = f"{TRAIN} {_tiny('matt_bc')}"
EVAL_20 = ("--episodes 20 --seeds 57-76 --max-steps 1000", "--episodes 1 --seeds 57-57 --max-steps 4")
EVAL_6 = ("--episodes 6 --seeds 0-5 --max-steps 1000", "--episodes 1 --seeds 0-0 --max-steps 4")
LEROBOT_EVAL = (
    ("--eval.n_episodes=4", "--eval.n_episodes=1"),
    ("--eval.batch_size=2", "--eval.batch_size=1"),
)
CKPT = ("outputs/train/matt_diff/checkpoints/last/pretrained_model", "matt_diff")
# Blocks whose commands run in other blocks are only parsed, to keep the suite short.
SHORT = "parsed only, to keep the suite short:"

TABLE: dict[str, Entry] = {
    "README.md > Install": Entry(
        run=False, why="installs packages: the Makefile target and the pyproject extras are checked"
    ),
    "README.md > The two commands": Entry(
        run=False, why="make demo is tests/test_demo.py's run and make test is this suite: targets checked"
    ),
    "README.md > Quick start with LeRobot's own commands": Entry(
        subs=(
            ("--episodes 120 --max-steps 1000 --workers 2", "--episodes 2 --max-steps 16 --workers 1"),
            ("--steps=10000 --batch_size=32", DIFF),
            ("--env.episode_length=1000", "--env.episode_length=4"),
            *LEROBOT_EVAL,
        ),
        expect=("outputs/eval/matt_diff/eval_info.json", "outputs/eval/matt_diff/episode_metrics.jsonl"),
    ),
    "docs/baselines.md > BC": Entry(
        subs=(("--steps=3000 --batch_size=32 --num_workers=2", BC),),
        parse=("presets/cpu.json",),
        why=f"{SHORT} the preset route is the alternative to the first training (its preset is parsed)",
        fixtures=(("outputs/datasets/matt_expert", "dataset"),),
        expect=("outputs/train/matt_bc/checkpoints/last",),
    ),
    "docs/baselines.md > DQN": Entry(
        subs=(("--timesteps 200000", "--timesteps 16"), ("--timesteps 2000", "--timesteps 16")),
        expect=("outputs/dqn/dqn_checkpoint.json", "outputs/dqn_smoke/dqn_checkpoint.json"),
    ),
    "docs/baselines.md > DQN [2]": Entry(
        subs=(
            ("--timesteps 60000", "--timesteps 16"),
            EVAL_20,
            ("reference|paper --out outputs/ship/eval/dqn_reference|paper", "reference --out outputs/e"),
        ),
        expect=("outputs/e/results.md",),
    ),
    "docs/baselines.md > Benchmarks": Entry(
        subs=(("--runs 3", "--runs 1 --bc-steps 2"), ("--dqn-steps 1500", "--dqn-steps 8")),
    ),
    "docs/benchmarks.md > Env": Entry(subs=(("--steps 1000 --repeats 5", "--steps 4 --repeats 1"),)),
    "docs/experiments.md > Legacy experts (RRT*, fixed margin)": Entry(
        subs=(("--episodes 20", "--episodes 1 --steps 4"), ("--episodes 5", "--episodes 1 --steps 4")),
        run=False,
        why=f"{SHORT} perf experts runs with both backends in docs/experts.md and docs/floor_plans.md",
    ),
    "docs/experiments.md > Inference and training, 2026-12-14 (the old cpu sizes)": Entry(
        subs=(
            ("episodes=3, max_steps=300", "episodes=1, max_steps=16"),
            ("--repeats 7", "--repeats 1"),
            (
                "--batch-size 32 --num-workers 2 --train-steps 10",
                "--batch-size 2 --num-workers 0 --train-steps 1",
            ),
            ("--steps=200 --batch_size=16 --log_freq=20", DIFF),
        ),
        parse=("--preset paper", "lerobot-train"),
        why="the paper-size model is slow on CPU (the cpu-preset line runs the same code); the training is "
        f"{SHORT} it runs in README.md's quick start",
    ),
    "docs/benchmarks.md > Observation value checks, 2026-12-21": Entry(
        subs=(("--repeats 21", "--repeats 1"),)
    ),
    "docs/benchmarks.md > Baselines": Entry(
        subs=(
            ("--timesteps 40000", "--timesteps 16"),
            ("--episodes 3 --seeds 57-59", "--episodes 1 --seeds 57-57"),
            ("--max-steps 1000", "--max-steps 4"),
        ),
        run=False,
        why=f"{SHORT} train-dqn on the four maps runs in docs/baselines.md > DQN, a DQN evaluated in DQN [2]",
    ),
    "docs/benchmarks.md > Sanity rows and experts on `evaluation_map.png`": Entry(
        subs=(
            ("--episodes 20 --seeds 57-76", "--episodes 1 --seeds 57-57"),
            ("--max-steps 1000", "--max-steps 4"),
        ),
        run=False,
        why=f"{SHORT} evaluate on evaluation_map.png runs in docs/baselines.md > DQN [2] and "
        "docs/experiments.md > 10.",
    ),
    "docs/benchmarks.md > Cost of the metrics": Entry(
        subs=(("number=20000", "number=20"), ("/20000", "/20"))
    ),
    "docs/experiments.md > The codebase reshaping: old and new code in one run": Entry(
        run=False, why="benchmarks two whole checkouts in fresh processes, 7 runs each (minutes)"
    ),
    "docs/dataset.md > Commands": Entry(
        subs=(
            (
                "--episodes 300 --max-steps 1000 \\\n    --workers 2",
                "--episodes 3 --max-steps 16 \\\n    --workers 1",
            ),
            ("--dataset.root=data/matt_experts\n", f"--dataset.root=data/matt_experts {DIFF}\n"),
        ),
        parse=(r"train_map_0\.png", "--recovery", "--dagger-policy"),
        why="variants of the first build, into its folder: a reader runs one of them",
        fixtures=(CKPT,),
    ),
    "docs/dataset.md > Look at your data": Entry(
        parse=("--episode-index 0 --save", "--episode-index 0$"),
        why="rerun (the viz extra) is not installed by make install; the --png line runs",
        fixtures=(("outputs/demo/dataset", "dataset"),),
        expect=("ep0.png",),
    ),
    "docs/dataset_tools.md > LeRobot's dataset tools on our datasets": Entry(
        run=False,
        why=f"{SHORT} tests/dataset_builders/test_edit_dataset.py runs the same four operations through "
        "lerobot-matt edit-dataset",
    ),
    "docs/env.md > Commands": Entry(subs=(("--steps 1000 --repeats 5", "--steps 4 --repeats 1"),)),
    "docs/evaluation.md > Commands": Entry(
        subs=(
            (
                "matt_diff=CKPT,matt_diff_safe=CKPT,matt_diff_nomap=CKPT,bc=CKPT,dqn=DQN_DIR",
                "matt_diff=$CKPT,matt_diff_safe=$CKPT,matt_diff_nomap=$NOMAP,bc=$BC,dqn=$DQN",
            ),
            ("--episodes 20 --seeds 57-76", "--episodes 1 --seeds 57-57"),
            ("--max-steps 1000 --workers 2", "--max-steps 4 --workers 1"),
            ("--episodes 4 --seeds 0-3", "--episodes 1 --seeds 0-0 --max-steps 4"),
        ),
        env=(("CKPT", "@matt_diff"), ("NOMAP", "@matt_diff_nomap"), ("BC", "@matt_bc"), ("DQN", "@dqn")),
        parse=(r"evaluation_map\.png",),
        why=f"{SHORT} the two runs of all ten methods (every method runs in another block); the "
        "procedural-plan line runs",
        expect=("outputs/evaluate/results.md",),
    ),
    "docs/evaluation.md > How large the noise is": Entry(
        subs=(
            ("--seeds 57-76 --max-steps 1000", "--seeds 57-57 --max-steps 4"),
            ("for k in 0 1 2", "for k in 0 1"),
        ),
        expect=("outputs/spread/s1/results.md", "outputs/spread/default/results.md"),
    ),
    "docs/evaluation.md > What the policy cannot see (`info-gap`, `plot-explored`)": Entry(
        subs=(("--seeds 57-76 --max-steps 1000", "--seeds 57-57 --max-steps 4"),),
        fixtures=(("outputs/eval_reference", "eval_run"), ("outputs/spread/s1", "eval_run")),
        expect=("outputs/info_gap/info_gap.json", "outputs/explored_over_time.png"),
    ),
    "docs/evaluation_in_lerobot.md > Getting them out of `lerobot-eval`": Entry(
        subs=(("--env.type=matt_tracking", "--env.type=matt_tracking --env.episode_length=4"), *LEROBOT_EVAL),
        fixtures=(CKPT,),
        expect=("outputs/eval/matt_diff/episode_metrics.jsonl",),
    ),
    "docs/experts.md > Benchmark": Entry(subs=(("--episodes 20", "--episodes 1 --steps 4"),)),
    "docs/floor_plans.md > Map specs: one grammar everywhere": Entry(
        subs=(
            ("--methods frontier --episodes 1", "--methods frontier --episodes 1 --max-steps 4"),
            ("--episodes 6", "--episodes 2 --max-steps 4"),
            ("--episodes 1\nlerobot-matt perf env", "--episodes 1 --steps 4\nlerobot-matt perf env"),
            ("--map procedural-tight:7\n", "--map procedural-tight:7 --steps 4 --repeats 1\n"),
            ("--timesteps 1000", "--timesteps 16"),
        ),
        expect=("data/tight/meta/matt_build.json", "outputs/dqn_tight/dqn_checkpoint.json"),
    ),
    "docs/floor_plans.md > The generator": Entry(subs=(("{0..19}", "{0..1}"),), expect=("plans/",)),
    "docs/floor_plans.md > Figures": Entry(subs=(("seq 0 19", "seq 0 1"), ("--steps 1000", "--steps 4"))),
    "docs/floor_plans.md > Figures [2]": Entry(subs=(("seq 0 19", "seq 0 1"), ("--steps 1000", "--steps 4"))),
    "docs/floor_plans.md > Figures [3]": Entry(
        subs=(("--episodes 20", "--episodes 1"), ("--steps 1000", "--steps 4"))
    ),
    "docs/floor_plans.md > The policy on tight plans (held-out plans)": Entry(
        subs=(
            ("seq 900101 900110", "seq 900101 900101"),
            ("--episodes 2 --seeds 57-58 --max-steps 1000", "--episodes 1 --seeds 57-57 --max-steps 4"),
        ),
        expect=("outputs/eval_tight/900101/episodes.csv",),
    ),
    "docs/floor_plans.md > The policy on tight plans (held-out plans) [2]": Entry(
        fixtures=(("outputs/eval_tight/900101", "eval_run"),),
    ),
    "docs/policy.md > 1. Train and evaluate": Entry(
        subs=(
            ("--output_dir=outputs/train/matt_diff\n", f"--output_dir=outputs/train/matt_diff {DIFF}\n"),
            (
                "--dataset.root=outputs/datasets/matt_expert\nlerobot-train",
                f"--dataset.root=outputs/datasets/matt_expert {DIFF}\nlerobot-train",
            ),
        ),
        run=False,
        why=f"{SHORT} --policy.type and --config_path trainings run in docs/dataset.md and README.md",
    ),
    "docs/policy.md > 1. Train and evaluate [2]": Entry(
        subs=(
            ("--env.episode_length=1000", "--env.episode_length=4"),
            ("--eval.n_episodes=10", "--eval.n_episodes=1"),
            ("--eval.batch_size=2", "--eval.batch_size=1"),
        ),
        fixtures=(CKPT,),
        expect=("outputs/eval/matt_diff/eval_info.json",),
    ),
    "docs/experiments.md > 1. Diagnosis before tuning": Entry(
        subs=(
            ("--episodes 3 --max-steps 400", "--episodes 1 --max-steps 16"),
            ("--steps=4000 --batch_size=32 --num_workers=1", DIFF),
            ("--log_freq=100", "--log_freq=1"),
            ("checkpoints/004000", "checkpoints/000002"),
            ("--episodes 0-2 --max-steps 400 --samples 8", "--episodes 0 --max-steps 4 --samples 2"),
        ),
    ),
    "docs/experiments.md > 4. Training run": Entry(
        subs=(
            ("--episodes 120 --max-steps 1000 --workers 2", "--episodes 2 --max-steps 16 --workers 1"),
            ("--steps=10000 --batch_size=32 --num_workers=1", DIFF),
            ("--log_freq=100", "--log_freq=1"),
            ("--log-freq 100", "--log-freq 1 --windows 2 --batch-size 2"),
        ),
        # The block's comment describes the held-out build instead of running it.
        fixtures=(("outputs/ship/dataset_val", "dataset"),),
        expect=("outputs/ship/val_clr/val_loss.json",),
    ),
    "docs/policy.md > 6. The shipped model": Entry(
        subs=(("--env.episode_length=1000", "--env.episode_length=4"), *LEROBOT_EVAL),
        expect=("outputs/eval/shipped/eval_info.json",),
    ),
    "docs/policy.md > 7. Results on `evaluation_map.png`": Entry(
        subs=(EVAL_20, ("--workers 2", "--workers 1")),
        run=False,
        why=f"{SHORT} evaluate with tagged variants runs in docs/experiments.md > 10.",
    ),
    "docs/experiments.md > 7. Results on `evaluation_map.png`, model by model": Entry(
        subs=(
            EVAL_20,
            (
                "reference|paper --methods matt_diff_safe=$S --out outputs/tiebreak/eval_reference|paper",
                "reference --methods matt_diff_safe=$S --out outputs/tiebreak/eval_reference",
            ),
        ),
        env=(("S", "pretrained/matt_diff_cpu"),),
        run=False,
        why=f"{SHORT} the shipped model and the experts are evaluated in docs/floor_plans.md > The policy on "
        "tight plans",
        fixtures=(
            ("outputs/ship/train/matt_diff/checkpoints/004000/pretrained_model", "matt_diff"),
            ("outputs/ship/train/matt_diff_clean/checkpoints/004000/pretrained_model", "matt_diff"),
        ),
    ),
    "docs/policy.md > 7. Results on `evaluation_map.png` [2]": Entry(
        subs=(
            # $T is expanded unquoted: the tiny flags (quoted) go on each training line instead.
            (
                "--steps=10000 --batch_size=32 \\\n  --num_workers=1",
                "--steps=2 --batch_size=2 \\\n  --num_workers=0",
            ),
            ("--log_freq=100", "--log_freq=1"),
            ("--policy.heading_input=true $T", f"--policy.heading_input=true $T {_tiny('matt_bc')}"),
            (
                "--policy.clearance_input=false $T",
                f"--policy.clearance_input=false $T {_tiny('matt_diff')}",
            ),
            (
                "lerobot-matt evaluate ... --protocol reference|paper",
                "lerobot-matt evaluate --map $MAPS/evaluation_map.png --seeds 57-57 --max-steps 4 "
                "--protocol reference",
            ),
        ),
        run=False,
        why=f"{SHORT} parsing builds both configs (the no-map one needs clearance_input=false); training "
        "runs in docs/experiments.md > 4., evaluate in 10.",
    ),
    "docs/experiments.md > 8. DAgger rounds (`build-dataset --dagger-policy`)": Entry(
        subs=(
            ("--episodes 60 --max-steps 1000 --workers 2", "--episodes 1 --max-steps 16 --workers 1"),
            ("--steps=3000 --batch_size=32 --num_workers=1", TRAIN),
            ("--log_freq=100", "--log_freq=1"),
        ),
        fixtures=(("outputs/ship/dataset", "dataset"),),
        expect=("outputs/dagger/train/checkpoints/last",),
    ),
    "docs/experiments.md > 10. Expert labels next to walls": Entry(
        subs=(
            EVAL_20,
            ("--protocol paper|reference", "--protocol paper"),
            ("--workers 2", "--workers 1"),
            ("t015_paper|reference", "t015_paper"),
        ),
        env=(("T015", "@matt_diff"),),
        expect=("outputs/fix/eval/t015_paper/results.md",),
    ),
    "docs/experiments.md > 11. Safe-sampling settings, chosen on held-out plans": Entry(
        subs=(EVAL_6, ("--workers 2", "--workers 1")),
        env=(("T03", "@matt_diff"),),
        run=False,
        why=f"{SHORT} evaluate with tagged variants runs in docs/experiments.md > 10.",
    ),
    "docs/experiments.md > Information gap: the commands": Entry(
        run=False,
        why=f"{SHORT} info-gap and plot-explored run in docs/evaluation.md > What the policy cannot see, "
        "evaluate with the experts in docs/evaluation.md > Commands",
    ),
    "docs/scaling.md > Recipe: N machines, the Hub as meeting point": Entry(
        run=False,
        why="runs machine by machine, with the Hub as a local folder, in test_scaling_recipe_as_documented",
    ),
    "docs/scaling.md > 2. Training on several processes / GPUs": Entry(
        subs=(("--policy.device=cpu ...", "--policy.device=cpu --dataset.repo_id=USER/matt_experts"),),
        run=False,
        why="4 GPUs / 2 processes: tests/policies/matt_diff/test_accelerate_launch.py runs the 2-process "
        "launch",
    ),
    "docs/scaling.md > 3. Evaluation across machines": Entry(
        subs=(
            ("--seeds 57-66 --methods ...", "--seeds 57-57 --max-steps 4 --methods frontier,stationary"),
            ("--seeds 67-76 --methods ...", "--seeds 58-58 --max-steps 4 --methods frontier,stationary"),
        ),
        run=False,
        why=f"{SHORT} tests/evaluation/test_merge_results.py runs the same split and merge-results",
    ),
}
