"""The Hub model card (``README.md``) of an exported MATT-Diff model folder, and its publication.

The card is a pure function of the folder: ``config.json``, ``train_config.json``, ``model.safetensors``
and ``eval_results.json``, the ``results.json`` that ``lerobot-matt evaluate`` wrote for this model,
copied in unchanged by the export step (``python -m lerobot_matt.pretrained MODEL --results FILE``).
Every number of the card comes from that file. Its meta records the sha256 of the weights it evaluated
and their config (``evaluation.learned.policy_fingerprint``), and a card is refused for a model they do
not match (the configs compared as this code loads them, so a re-save of the same settings passes):
retrained weights or changed settings never get the old numbers.

The metadata is ``huggingface_hub``'s: ``ModelCardData`` (``library_name: lerobot``, the license, tags,
the training dataset, ``pipeline_tag: robotics``) with one ``EvalResult`` per metric, which the Hub
shows as the ``model-index``. ``push_model`` uploads the folder with this card;
``MattDiffPolicy.push_to_hub`` calls it, in place of LeRobot's upload, which carries no card (and
whose ``push_model_to_hub`` writes LeRobot's generic template).
"""

from __future__ import annotations

import json
import math
import shutil
import tempfile
import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

from huggingface_hub import EvalResult, HfApi, ModelCard, ModelCardData

from lerobot_matt.envs.presets import REFERENCE_EPISODE_STEPS, REFERENCE_EVAL_SEEDS
from lerobot_matt.evaluation.learned import policy_fingerprint
from lerobot_matt.evaluation.metric_names import PER_STEP, TABLE, MetricName
from lerobot_matt.evaluation.writers import RESULTS_FORMAT_VERSION

if TYPE_CHECKING:
    from huggingface_hub import CommitInfo
    from lerobot.policies.pretrained import PreTrainedPolicy

CARD = "README.md"
EVAL_RESULTS = "eval_results.json"
# A folder inside the repository is named by its path from the root in the card's commands (the same
# card whatever the working directory); one elsewhere by its name.
REPO_ROOT = Path(__file__).resolve().parents[1]
# The repository's LICENSE (Apache 2.0, tests/test_model_card.py checks) as the Hub spells it.
LICENSE: Final = "apache-2.0"
TAGS: Final = (
    "lerobot",
    "robotics",
    "diffusion-policy",
    "matt-diff",
    "matt_diff",
    "active-target-tracking",
    "multi-target-tracking",
    "active-perception",
)
PAPER: Final = (
    "MATT-Diff: Multimodal Active Target Tracking by Diffusion Policy (Liu, Atanasov, Koga; L4DC 2026)"
)
# The recipe of the data the card knows how to describe: ``make ship``'s (tests/test_model_card.py checks
# these lines against the Makefile's ``ship`` target).
SHIP_DATASET: Final = "local/matt_procedural"
SHIP_BUILD: Final = (
    "lerobot-matt build-dataset --repo-id local/matt_procedural --root outputs/ship/dataset \\\n"
    "  --maps procedural --experts frontier,uncertainty,time --episodes 120 --max-steps 1000 --workers 2 \\\n"
    '  --seed 0 --recovery --env-kwargs \'{"preset": "reference", "collision_mode": "block"}\''
)
SHIP_PRESET: Final = "policies/matt_diff/presets/cpu.json"
# Facts about particular weights that no file of the folder holds, keyed by their sha256.
WEIGHT_NOTES: Final[dict[str, str]] = {
    # pretrained/matt_diff_cpu as shipped on 2026-12-18 (docs/policy.md, sections 4, 6 and 10).
    "0751569f281938869bcfcf4d4acfc1feb4b8d8e528642f27113a1230937d1d3c": (
        "These weights were trained on 2026-12-18 on this recipe's data as the experts then wrote it, before "
        "their near-wall label fix; `make ship` now builds the fixed-label data, whose model came out within "
        "noise of this one and was not shipped."
    ),
}
# The rows of the evaluation the card compares the model with (``evaluation_command`` runs them), and
# how it calls them.
PLAIN: Final = "matt_diff"
FRONTIER: Final = "frontier"
COMPARED: Final[dict[str, str]] = {
    PLAIN: "this model with plain sampling, `--policy.safe_sampling=false`",
    FRONTIER: "frontier-exploration expert",
    "stationary": "never moves",
}


class ModelCardError(ValueError):
    """The folder's files cannot make a card: the message names the file and what to run."""


def _read_json(path: Path) -> Any:
    if not path.is_file():
        raise ModelCardError(f"{path} is missing")
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ModelCardError(f"{path} is not JSON: {exc}") from exc


# The evaluation a card reports: the paper's evaluation episodes (``check_results`` holds a results.json
# to them, so the command the card shows is the one that made its numbers).
EVAL_MAP: Final = "evaluation_map.png"
EVAL_PROTOCOL: Final = "reference"
EVAL_SAMPLING_SEED: Final = 0


def evaluation_command(model_dir: Path | str, out: str = "outputs/eval_card") -> str:
    """The ``lerobot-matt evaluate`` run whose ``results.json`` a card reads (``$MAPS``: the paper's floor
    plans)."""
    seeds, steps = f"{REFERENCE_EVAL_SEEDS[0]}-{REFERENCE_EVAL_SEEDS[-1]}", REFERENCE_EPISODE_STEPS
    return (
        f"lerobot-matt evaluate --map $MAPS/{EVAL_MAP} --seeds {seeds} --max-steps {steps} \\\n"
        f"  --protocol {EVAL_PROTOCOL} --methods matt_diff_safe={model_dir},matt_diff={model_dir},frontier,"
        f"stationary \\\n  --workers 2 --out {out}"
    )


@dataclass(frozen=True)
class Row:
    """One method of the evaluation, as the card shows it."""

    label: str
    entry: dict[str, Any]  # the method's block of results.json

    def table(self, key: str) -> dict[str, Any]:
        return dict(self.entry["reference_table"][TABLE[key].key])

    def per_step(self, key: str) -> dict[str, Any]:
        return dict(self.entry["paper_episode"][PER_STEP[key].key])

    def behaviour(self, key: str) -> dict[str, Any]:
        return dict(self.entry["behaviour"][key])


@dataclass(frozen=True)
class CardInputs:
    """What the card is made of, read and checked from the folder."""

    model_dir: Path
    config: dict[str, Any]
    train: dict[str, Any]
    results: dict[str, Any]
    model: Row
    others: tuple[Row, ...]
    weights_sha256: str
    n_parameters: int


def _n_parameters(weights: Path) -> int:
    from safetensors import safe_open

    with safe_open(str(weights), "np") as fh:
        return sum(math.prod(fh.get_slice(k).get_shape()) for k in fh.keys())


def _decoded(config: Mapping[str, Any]) -> Any:
    """A saved policy config as this code loads it (``PreTrainedConfig.from_pretrained``: an older save
    is migrated), so that two saves of the same settings compare equal whatever their version."""
    from lerobot.configs.policies import PreTrainedConfig

    import lerobot_matt  # noqa: F401  (registers the policy types and their config migration)

    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "config.json").write_text(json.dumps(config), encoding="utf-8")
        return PreTrainedConfig.from_pretrained(tmp)


def check_results(results: Mapping[str, Any], where: Path, model_dir: Path) -> tuple[int, str]:
    """The index of the method of ``results`` that evaluated ``model_dir`` as ``lerobot-eval`` runs it
    (its default sampling) with the same weights and config, and the weights' sha256;
    ``ModelCardError`` naming ``where`` and the command to run otherwise."""
    version = results.get("format_version")
    if version != RESULTS_FORMAT_VERSION:
        raise ModelCardError(
            f"{where} has format_version {version!r}, the card reads {RESULTS_FORMAT_VERSION}: evaluate the "
            f"model again:\n{evaluation_command(model_dir)}"
        )
    meta = results["meta"]
    settings = {
        "map": Path(str(meta.get("map"))).name,
        "seeds": tuple(meta.get("seeds", ())),
        "max_steps": meta.get("max_steps"),
        "protocol": meta.get("protocol"),
        "sampling_seed": meta.get("sampling_seed"),
    }
    wanted = {
        "map": EVAL_MAP,
        "seeds": REFERENCE_EVAL_SEEDS,
        "max_steps": REFERENCE_EPISODE_STEPS,
        "protocol": EVAL_PROTOCOL,
        "sampling_seed": EVAL_SAMPLING_SEED,
    }
    other = {k: v for k, v in settings.items() if v != wanted[k]}
    if other:
        raise ModelCardError(
            f"{where} was run with {other}; the card reports the paper's evaluation episodes {wanted}:\n"
            f"{evaluation_command(model_dir)}"
        )
    fingerprint = policy_fingerprint(model_dir)
    kind = "matt_diff_safe" if fingerprint["config"].get("safe_sampling") else "matt_diff"
    matches = [
        i
        for i, m in enumerate(results["meta"]["methods"])
        if m.get("kind") == kind and m.get("weights_sha256") == fingerprint["weights_sha256"]
    ]
    if len(matches) != 1:
        raise ModelCardError(
            f"{where} holds {len(matches)} {kind!r} rows of the weights in {model_dir / 'model.safetensors'} "
            f"(sha256 {fingerprint['weights_sha256'][:12]}...), expected 1: evaluate this model:\n"
            f"{evaluation_command(model_dir)}"
        )
    then = _decoded(results["meta"]["methods"][matches[0]]["config"])
    now = _decoded(fingerprint["config"])
    if then != now:
        changed = sorted(k for k in vars(now) if getattr(then, k, None) != getattr(now, k))
        raise ModelCardError(
            f"{model_dir / 'config.json'} changed since {where} was evaluated ({changed}): evaluate the "
            f"model again:\n{evaluation_command(model_dir)}"
        )
    return matches[0], fingerprint["weights_sha256"]


def read_inputs(model_dir: Path) -> CardInputs:
    """Read and check the folder's files (``ModelCardError`` naming the file and the fix)."""
    results_path = model_dir / EVAL_RESULTS
    if not results_path.is_file():
        raise ModelCardError(
            f"{model_dir} has no {EVAL_RESULTS} for its model card: evaluate the model, then export it with "
            f"the results:\n{evaluation_command(model_dir)}\n"
            f"python -m lerobot_matt.pretrained {model_dir} --results outputs/eval_card/results.json"
        )
    results = _read_json(results_path)
    index, weights_sha = check_results(results, results_path, model_dir)
    train = _read_json(model_dir / "train_config.json")
    dataset = train.get("dataset", {}).get("repo_id")
    if dataset != SHIP_DATASET:
        raise ModelCardError(
            f"{model_dir / 'train_config.json'} trained on {dataset!r}; the card describes the data of "
            f"`make ship` ({SHIP_DATASET!r}) only"
        )
    rows = [Row(str(m["method"]), m) for m in results["methods"]]
    missing = sorted(set(COMPARED) - {r.label for r in rows})
    if missing:
        raise ModelCardError(
            f"{results_path} has no {missing} rows, which the card compares the model with: evaluate "
            f"with them:\n{evaluation_command(model_dir)}"
        )
    return CardInputs(
        model_dir=model_dir,
        config=_read_json(model_dir / "config.json"),
        train=train,
        results=results,
        model=rows[index],
        others=tuple(r for i, r in enumerate(rows) if i != index),
        weights_sha256=weights_sha,
        n_parameters=_n_parameters(model_dir / "model.safetensors"),
    )


def shown_dir(model_dir: Path) -> str:
    """How the card's commands name ``model_dir``: its path from the repository root, else its name."""
    try:
        return model_dir.resolve().relative_to(REPO_ROOT).as_posix()
    except ValueError:
        return model_dir.name


def _seeds_cli(seeds: Sequence[int]) -> str:
    if len(seeds) > 1 and list(seeds) == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}-{seeds[-1]}"
    return ",".join(str(s) for s in seeds)


def _finite(value: Any, what: str, where: Path) -> float:
    if value is None or not math.isfinite(float(value)):
        raise ModelCardError(f"{where} holds no value for {what}")
    return float(value)


def eval_results(inputs: CardInputs) -> list[EvalResult]:
    """The ``model-index`` entries: the model's row of ``eval_results.json``, value for value."""
    meta, where = inputs.results["meta"], inputs.model_dir / EVAL_RESULTS
    map_name = Path(meta["map"]).name
    seeds = _seeds_cli(meta["seeds"])
    common: dict[str, Any] = {
        "task_type": "robotics",
        "task_name": "Active multi-target tracking",
        "dataset_type": "matt_tracking",
        "dataset_name": (
            f"{map_name}, {meta['n_episodes']} episodes (seeds {seeds}), {meta['protocol']} protocol"
        ),
        "dataset_config": str(meta["protocol"]),
        "dataset_split": f"seeds {seeds}",
        "dataset_args": {
            "map": map_name,
            "seeds": seeds,
            "max_steps": meta["max_steps"],
            "sampling_seed": meta["sampling_seed"],
        },
    }
    row = inputs.model

    def result(metric_type: str, name: str, stat: Mapping[str, Any]) -> EvalResult:
        # The 95 % interval rides along where there is one (it needs two episodes with a value).
        lo, hi = stat["ci_low"], stat["ci_high"]
        ci = lo is not None and hi is not None and math.isfinite(lo) and math.isfinite(hi)
        return EvalResult(
            metric_type=metric_type,
            metric_name=name,
            metric_value=_finite(stat["mean"], metric_type, where),
            metric_args={"ci95": [float(lo), float(hi)]} if ci else None,
            **common,
        )

    out = [
        result(
            TABLE[k].key,
            f"{TABLE[k].label} (the Table's per-target terms, as the authors computed it)",
            row.table(k),
        )
        for k in ("rmse", "nll", "entropy")
    ]
    out += [
        result(
            PER_STEP[k].key,
            f"{PER_STEP[k].label} (the paper's per-step formula, episode mean)",
            row.per_step(k),
        )
        for k in ("rmse", "nll", "entropy")
    ]
    out += [
        result(
            "explored_fraction", "explored fraction of the free space", row.behaviour("explored_fraction")
        ),
        result(
            "targets_ever_detected_fraction",
            "fraction of an episode's targets ever detected",
            row.behaviour("targets_ever_detected_fraction"),
        ),
        result("collision_freeze", "episodes frozen at a wall (fraction)", row.behaviour("collision_freeze")),
    ]
    return out


def _pm_ci(stat: Mapping[str, Any], digits: int = 3) -> str:
    mean, std, lo, hi = (stat.get(k) for k in ("mean", "std", "ci_low", "ci_high"))
    if mean is None:
        return "n/a"
    cell = f"{mean:.{digits}f}" + (f" ± {std:.{digits}f}" if std is not None else "")
    return cell + (f" [{lo:.{digits}f}, {hi:.{digits}f}]" if lo is not None and hi is not None else "")


def _count(row: Row, key: str) -> str:
    n = row.entry["n_episodes"]
    return f"{round(row.behaviour(key)['mean'] * n)} / {n}"


def _results_tables(inputs: CardInputs, model_label: str) -> str:
    rows = [
        (model_label, inputs.model),
        *[(f"{r.label} ({COMPARED[r.label]})", r) for r in inputs.others if r.label in COMPARED],
    ]
    head = ["Method", *[TABLE[k].label for k in ("rmse", "nll", "entropy")]]
    head += ["targets ever detected", "explored", "frozen", "collision ends"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for label, r in rows:
        cells = [label, *[_pm_ci(r.table(k)) for k in ("rmse", "nll", "entropy")]]
        cells += [
            f"{r.entry['targets_ever_detected']} / {r.entry['n_targets']}",
            _pm_ci(r.behaviour("explored_fraction")),
        ]
        cells += [_count(r, "collision_freeze"), _count(r, "collision_terminated")]
        lines.append("| " + " | ".join(cells) + " |")
    per_step = ["", "| Method | " + " | ".join(PER_STEP[k].label for k in ("rmse", "nll", "entropy")) + " |"]
    per_step.append("|---|---|---|---|")
    for label, r in rows:
        cells = []
        for k in ("rmse", "nll", "entropy"):
            stat = r.per_step(k)
            n = (
                f" (n={stat['n']} episodes with a detection)"
                if k == "rmse" and stat["n"] != r.entry["n_episodes"]
                else ""
            )
            cells.append(_pm_ci(stat) + n)
        per_step.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines + per_step)


def _names(names: Mapping[str, MetricName]) -> str:
    return ", ".join(f"`{m.key}`" for m in names.values())


def _reflow(markdown: str, width: int = 104) -> str:
    """Paragraphs and bullet items re-wrapped to ``width`` (the values filled in vary in length); code
    blocks, tables and headings as they are."""
    out: list[str] = []
    block: list[str] = []
    in_fence = False

    def flush() -> None:
        if block:
            bullet = block[0].startswith("* ")
            text = " ".join(line.strip() for line in block)
            out.extend(
                textwrap.wrap(
                    text,
                    width,
                    subsequent_indent="  " if bullet else "",
                    break_long_words=False,
                    break_on_hyphens=False,
                )
            )
            block.clear()

    for line in markdown.split("\n"):
        if line.startswith("```"):
            flush()
            in_fence = not in_fence
            out.append(line)
        elif in_fence or not line.strip() or line.startswith(("#", "|")):
            flush()
            out.append(line)
        else:
            if line.startswith("* "):
                flush()
            block.append(line)
    flush()
    return "\n".join(out)


def card_text(inputs: CardInputs, repo_id: str | None = None) -> str:
    """The card's prose (below the YAML front matter). ``repo_id``: the Hub repository the commands load
    the model from; None: the folder's path in this repository."""
    c, t, meta = inputs.config, inputs.train, inputs.results["meta"]
    local = inputs.model_dir.name if repo_id is not None else shown_dir(inputs.model_dir)
    model = repo_id if repo_id is not None else local
    label = f"{inputs.model.label} (this model, its default safe sampling)"
    frontier = next(r for r in inputs.others if r.label == FRONTIER)
    plain = next(r for r in inputs.others if r.label == PLAIN)
    explored, f_explored, p_explored = (
        r.behaviour("explored_fraction")["mean"] for r in (inputs.model, frontier, plain)
    )
    size_mb = (inputs.model_dir / "model.safetensors").stat().st_size / 1e6
    features = ", ".join(f"`{k}` ({'x'.join(map(str, v['shape']))})" for k, v in c["input_features"].items())
    seeds = _seeds_cli(meta["seeds"])
    n_eval = meta["n_episodes"]
    note = WEIGHT_NOTES.get(inputs.weights_sha256)
    note_block = f"\n{note}\n" if note else ""
    ds = t["dataset"]
    train_cmd = (
        f"lerobot-train --config_path={SHIP_PRESET} --dataset.repo_id={ds['repo_id']} \\\n"
        f"  --dataset.root={ds['root']} --steps={t['steps']} --batch_size={t['batch_size']} "
        f"--num_workers={t['num_workers']} --save_freq={t['save_freq']} \\\n"
        f"  --log_freq={t['log_freq']} --seed={t['seed']} --output_dir={t['output_dir']}"
    )
    fetch = f"hf download {repo_id} --local-dir {local}\n" if repo_id is not None else ""
    opt = t["optimizer"]
    return _reflow(f"""
# MATT-Diff (cpu preset) for active multi-target tracking

A [LeRobot](https://github.com/huggingface/lerobot) 0.6 policy (`--policy.type=matt_diff`, the
`lerobot_policy_matt_diff` plugin) implementing {PAPER}. A mobile agent with a limited, occluded field of
view on an indoor floor plan must find and keep track of an unknown number of moving targets. The policy
imitates three expert planners (frontier exploration, uncertainty-based hybrid, time-based hybrid) as the
modes of one diffusion policy.

## The model

* **What it is:** LeRobot's diffusion policy (1-D conditional U-Net, down dims {c["down_dims"]},
  {c["noise_scheduler_type"]} with {c["num_inference_steps"]} inference steps, {c["horizon"]}-step action
  horizon, {c["n_action_steps"]} executed per chunk, {c["n_obs_steps"]} observation frames) whose global
  conditioning is MATT-Diff's: a map encoder (CNN stem, {c["map_n_layers"]} Performer layer of width
  {c["map_embed_dim"]} over the ego map's tokens) and a target encoder (a transformer of
  {c["target_n_layers"]} layer, width {c["target_embed_dim"]}, over the target beliefs), fused per frame.
  The `cpu` preset: {inputs.n_parameters / 1e6:.2f} M parameters ({size_mb:.1f} MB of
  `model.safetensors`), trained on 2 CPU cores.
* **What it sees** (the env `lerobot_matt/Tracking-v0`, `--env.type=matt_tracking`): {features}: the
  pose (x, y, heading), the Kalman belief of each of 6 target slots (mean and covariance), the mask of the
  detected slots, and a 4-channel ego map (known-free, unknown-free, visit frequency, current field of
  view; 2 px per cell, centred on the agent). It outputs a 2-D displacement per step (a fraction of the
  10 px maximum step).
* **Beyond the paper:** actions denoised in the agent's frame (`egocentric_actions`), the agent's own
  recent motion as an input (`motion_input`), a {c["clearance_sectors"]}-sector clearance scan of the ego
  map in the conditioning (`clearance_input`), and **safe sampling** (`safe_sampling`, on by default:
  {c["safe_n_candidates"]} candidate chunks, the one whose swept footprint keeps the most clearance from
  the walls of the observation's own ego map is executed, its motion predicted with the momentum it
  identifies from the observed poses, `safe_identify_momentum`). Plain sampling
  (`--policy.safe_sampling=false`) draws one chunk at temperature {c["sample_temperature"]}. The training
  data carries recovery episodes (DART noise, near-wall starts).

## Training

{t["steps"]} steps of batch {t["batch_size"]} with LeRobot's `lerobot-train`
({opt["type"].capitalize()}, lr {opt["lr"]}, {t["scheduler"]["name"]} schedule with
{t["scheduler"]["num_warmup_steps"]} warm-up steps, seed {t["seed"]}) on
`{ds["repo_id"]}`, a local LeRobotDataset v3 (not on the Hub): 120 episodes of the three experts on
procedurally generated floor plans (reference dynamics, `block` collisions, recovery data), so the
evaluation map below is out of distribution. `make ship` in the repository builds it and trains this
model:

```bash
{SHIP_BUILD}
{train_cmd}
```
{note_block}
## Evaluation

`lerobot-matt evaluate` on the paper's evaluation floor plan `{Path(meta["map"]).name}` (not shipped:
`$MAPS` is the folder of the paper's floor plans), {n_eval} episodes (seeds {seeds}, the authors' evaluation
episodes), {meta["max_steps"]} steps plus the spawn state, `{meta["protocol"]}` protocol (collisions freeze
the agent, as in the authors' evaluation), sampling seed {meta["sampling_seed"]}; every method on the same
episodes. The numbers below are read from `{EVAL_RESULTS}` (that run's `results.json`):

```bash
{evaluation_command(local, "outputs/eval_card")}
```

Two formulas are reported, and each name says which:

* **The paper's Table** ({_names(TABLE)}): the per-target terms of the authors' evaluation (squared error,
  NLL and differential entropy of the raw Kalman belief), per target the time average over every step,
  detected or not, pooled over all {inputs.model.entry["n_targets"]} targets: how the authors computed the
  paper's Table. Mean ± population std, [95 % CI] with the episodes as independent draws.
* **The paper's per-step formulas** ({_names(PER_STEP)}): per step over the detected targets (undetected
  ones as N(0, Σ̄), entropy as the sum of log det), averaged over the episode; mean ± std over episodes
  [95 % CI]. `lerobot-eval`'s `episode_metrics.jsonl` reports these: a `rmse_per_step_px` of
  {inputs.model.per_step("rmse")["mean"]:.1f} px is not comparable with this model's Table RMSE of
  {inputs.model.table("rmse")["mean"]:.1f} px.

## Results

{_results_tables(inputs, label)}

The model-index above lists this model's row. For reference, the paper's Table reports for its MATT-Diff
268.840 / 13.124 / 13.332 (Table RMSE / NLL / entropy).

## Limitations

* **It explores too little.** It explores {explored:.2f} of the free space where the frontier expert
  explores {f_explored:.2f}, and detects {inputs.model.entry["targets_ever_detected"]} of the
  {inputs.model.entry["n_targets"]} targets at least once (the frontier expert
  {frontier.entry["targets_ever_detected"]}).
* **Its safe sampling is what keeps it moving.** With plain sampling (one draw at temperature
  {c["sample_temperature"]}) it travels {plain.behaviour("path_length")["mean"]:.0f} px per episode
  against {inputs.model.behaviour("path_length")["mean"]:.0f}, explores {p_explored:.2f} and detects
  {plain.entry["targets_ever_detected"]} targets; `lerobot-eval` runs the default, safe sampling.
* Trained on procedural plans only, with a 2-core CPU budget; the paper's floor plans are out of
  distribution.
* A closed loop amplifies float rounding: the same weights take other paths on another CPU or ATen
  kernel set, and per-episode figures are not reproducible across machines (`figures.json`: the band the
  repository's test holds the model to).

## Use

Install the plugin (a clone of the repository, `pip install -e .`; LeRobot finds it by itself), then:

```bash
{fetch}lerobot-eval --policy.path={model} --env.type=matt_tracking \\
  --env.env_kwargs='{{"preset": "reference"}}' --env.episode_length=1000 --eval.n_episodes=4 \\
  --eval.batch_size=2 --policy.device=cpu --output_dir=outputs/eval/{inputs.model_dir.name} \\
  --env.episode_metrics_path=outputs/eval/{inputs.model_dir.name}/episode_metrics.jsonl
{evaluation_command(local, "outputs/eval_card")}
```

`lerobot-eval` writes `pc_success` (every target detected at least once and no collision ending) and,
per episode, the per-step formulas; `lerobot-matt evaluate` writes the Table and every other figure
above (`--map procedural:900001` runs without the paper's floor plans).
""")


def build_card(model_dir: Path, repo_id: str | None = None) -> ModelCard:
    """The card of ``model_dir``; ``repo_id`` goes into its commands (None: the folder's own path)."""
    inputs = read_inputs(Path(model_dir))
    data = ModelCardData(
        license=LICENSE,
        library_name="lerobot",
        pipeline_tag="robotics",
        tags=list(TAGS),
        datasets=[str(inputs.train["dataset"]["repo_id"])],
        model_name=inputs.model_dir.name,
        eval_results=eval_results(inputs),
    )
    return ModelCard(f"---\n{data.to_yaml()}\n---\n{card_text(inputs, repo_id)}")


def write_card(model_dir: Path, results: Path | None = None) -> Path:
    """The export step's card: copy ``results`` (a ``lerobot-matt evaluate`` results.json) into the folder
    as ``eval_results.json`` once it is checked against the model, then write ``README.md``."""
    model_dir = Path(model_dir)
    if results is not None:
        check_results(_read_json(results), results, model_dir)
        if results.resolve() != (model_dir / EVAL_RESULTS).resolve():
            shutil.copyfile(results, model_dir / EVAL_RESULTS)
    path = model_dir / CARD
    path.write_text(str(build_card(model_dir)), encoding="utf-8")
    return path


# PreTrainedConfig fields that say where a model lives or runs, not what it does.
_WHERE_FIELDS = ("device", "pretrained_path", "pretrained_revision", "push_to_hub", "repo_id", "private")


def _check_policy_is_folder(policy: PreTrainedPolicy, model_dir: Path) -> None:
    """The policy's weights and config must be the folder's: the card describes those."""
    import torch
    from safetensors.torch import load_file

    stored = load_file(str(model_dir / "model.safetensors"))
    current = policy.state_dict()
    differ = sorted(stored.keys() ^ current.keys())
    differ += sorted(
        k for k in stored.keys() & current.keys() if not torch.equal(stored[k], current[k].detach().cpu())
    )
    saved = _decoded(_read_json(model_dir / "config.json"))
    changed = sorted(
        k
        for k in vars(saved)
        if k not in _WHERE_FIELDS and getattr(policy.config, k, None) != getattr(saved, k)
    )
    if differ or changed:
        raise ModelCardError(
            f"the policy is not the model of {model_dir} (weights {differ[:3]}, config {changed[:5]} "
            "differ): save it with save_pretrained, evaluate and export that folder (python -m "
            "lerobot_matt.pretrained DIR --results ...), then push it"
        )


def push_model(
    policy: PreTrainedPolicy,
    repo_id: str,
    *,
    model_dir: str | Path | None,
    commit_message: str | None = None,
    private: bool | None = None,
    token: str | None = None,
    branch: str | None = None,
    create_pr: bool | None = None,
    allow_patterns: list[str] | str | None = None,
    ignore_patterns: list[str] | str | None = None,
    delete_patterns: list[str] | str | None = None,
    card_kwargs: dict[str, Any] | None = None,
) -> CommitInfo:
    """Upload the exported folder ``model_dir`` (weights, config, processors, train config, figures,
    ``eval_results.json``) with its card, whose commands load the model from ``repo_id``.

    ``policy`` must be the folder's model (weights and config equal); ``card_kwargs`` (LeRobot's template
    arguments) has no meaning for this card and is refused."""
    if model_dir is None:
        raise ModelCardError(
            "push_to_hub publishes an exported model folder with its card: pass model_dir= (the folder the "
            "policy was loaded from, exported by python -m lerobot_matt.pretrained), or load the policy "
            "with --policy.path, which sets config.pretrained_path"
        )
    if card_kwargs:
        raise ModelCardError(f"card_kwargs {sorted(card_kwargs)}: this card takes no template arguments")
    folder = Path(model_dir)
    _check_policy_is_folder(policy, folder)
    card = build_card(folder, repo_id=repo_id)
    api = HfApi(token=token)
    repo_id = api.create_repo(repo_id=repo_id, private=private, exist_ok=True).repo_id
    with tempfile.TemporaryDirectory() as tmp:
        staged = Path(tmp) / folder.name
        shutil.copytree(folder, staged, ignore=shutil.ignore_patterns(CARD))
        (staged / CARD).write_text(str(card), encoding="utf-8")
        return api.upload_folder(
            repo_id=repo_id,
            repo_type="model",
            folder_path=staged,
            commit_message=commit_message or "Upload the MATT-Diff policy with its model card",
            revision=branch,
            create_pr=create_pr,
            allow_patterns=allow_patterns,
            ignore_patterns=ignore_patterns,
            delete_patterns=delete_patterns,
        )
