"""``lerobot-matt perf policy``: MATT-Diff parameters, CPU inference latency per action chunk and
training throughput with LeRobot's dataloader (samples/s, share of each step spent waiting for data).

Inference runs on one thread on random weights (latency does not depend on the values). Training uses a
built dataset (``--root``), LeRobot's LeRobotDataset with the policy's delta timestamps, a torch
DataLoader, the policy's preprocessor, forward, backward and an Adam step, like ``lerobot-train``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import statistics
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import torch


def _preset_names() -> tuple[str, ...]:
    from lerobot_matt.policies.matt_diff.presets import PRESET_NAMES

    return PRESET_NAMES


PRESET_NAMES = _preset_names()


def _config(preset: str, inference_steps: int | None) -> Any:
    from lerobot_matt.envs.presets import make_params
    from lerobot_matt.policies.matt_diff.configuration_matt_diff import MattDiffConfig
    from lerobot_matt.policies.matt_diff.presets import policy_kwargs

    # Safe sampling predicts motion with the reference preset's dynamics (what `make reproduce` trains on).
    agent = make_params("reference")
    kwargs = {
        **policy_kwargs(preset),
        "device": "cpu",
        "safe_max_step_px": agent.agent.max_step,
        "safe_momentum": agent.agent.momentum,
        "safe_footprint_px": float(agent.agent.footprint_px),
        "safe_px_per_cell": float(agent.ego.px_per_cell),
    }
    if inference_steps is not None:
        kwargs["num_inference_steps"] = inference_steps
    return MattDiffConfig(**kwargs)


def _synthetic_features(n_slots: int, map_size: int) -> tuple[dict[str, Any], dict[str, Any]]:
    from lerobot.configs import FeatureType, PolicyFeature
    from lerobot.utils.constants import ACTION, OBS_STATE

    from lerobot_matt.policies.matt_diff.features import OBS_EGO_MAP, OBS_TARGET_MASK, OBS_TARGETS

    inputs = {
        OBS_STATE: PolicyFeature(type=FeatureType.STATE, shape=(3,)),
        OBS_TARGETS: PolicyFeature(type=FeatureType.STATE, shape=(n_slots, 5)),
        OBS_TARGET_MASK: PolicyFeature(type=FeatureType.STATE, shape=(n_slots,)),
        OBS_EGO_MAP: PolicyFeature(type=FeatureType.STATE, shape=(4, map_size, map_size)),
    }
    return inputs, {ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(2,))}


def _frame(gen: torch.Generator, n_slots: int, map_size: int) -> dict[str, torch.Tensor]:
    from lerobot.utils.constants import OBS_STATE

    from lerobot_matt.policies.matt_diff.features import OBS_EGO_MAP, OBS_TARGET_MASK, OBS_TARGETS

    targets = torch.rand(1, n_slots, 5, generator=gen) * 300
    targets[..., 3] = 0.0  # keep the covariances positive definite
    return {
        OBS_STATE: torch.tensor([[200.0, 150.0, 0.4]]),
        OBS_TARGETS: targets,
        OBS_TARGET_MASK: (torch.rand(1, n_slots, generator=gen) > 0.5).float(),
        OBS_EGO_MAP: (torch.rand(1, 4, map_size, map_size, generator=gen) > 0.7).float(),
    }


def parameter_counts(policy: Any) -> dict[str, int]:
    model = policy.diffusion
    enc = model.frame_encoder

    def count(module: Any) -> int:
        return sum(p.numel() for p in module.parameters()) if module is not None else 0

    return {
        "total": count(policy),
        "map_encoder": count(enc.map_encoder),
        "target_encoder": count(enc.target_encoder),
        # The fusion layer, the map LayerNorm and the absent-map embedding of the older frames.
        "fusion": count(enc.fuse)
        + count(enc.map_norm)
        + (enc.map_absent.numel() if enc.map_encoder is not None else 0),
        "unet": count(model.unet),
    }


def _timed(fn: Any) -> tuple[float, float]:
    """(wall ms, this thread's CPU ms) of one call."""
    w0, c0 = time.perf_counter(), time.thread_time()
    fn()
    return 1000 * (time.perf_counter() - w0), 1000 * (time.thread_time() - c0)


@contextmanager
def _without_value_checks() -> Iterator[None]:
    """The policy with its observation value checks (NaN / inf, documented ranges) switched off, to
    measure what they cost; shapes and keys are still checked."""
    from unittest import mock

    from lerobot_matt.policies.matt_diff import features

    with mock.patch.object(features, "check_observation_values", lambda *args: None):
        yield


def measure_inference(
    preset: str, inference_steps: int | None, repeats: int, seed: int = 0
) -> dict[str, Any]:
    """Median ms per action chunk (batch 1) in two forms: ``predict_action_chunk`` on a full T_o window
    (encodes T_o frames, one sampling), and T_a ``select_action`` calls (encodes T_a new frames once each,
    one sampling), which is what an episode pays per chunk.

    Both wall-clock and thread CPU time are reported: on a shared machine the wall time of anything
    longer than a scheduler slice includes other processes' turns, the CPU time does not. The
    ``select_action`` chunk is also timed without the observation value checks (alternating with the
    checked one in every repeat) and the checks alone on one frame.
    """
    from lerobot_matt.policies.matt_diff.features import OBS_EGO_MAP, check_observation_values
    from lerobot_matt.policies.matt_diff.modeling_matt_diff import MattDiffPolicy

    cfg = _config(preset, inference_steps)
    cfg.input_features, cfg.output_features = _synthetic_features(6, cfg.map_size)
    torch.manual_seed(seed)
    policy = MattDiffPolicy(cfg).eval()
    gen = torch.Generator().manual_seed(seed)
    frames = [_frame(gen, 6, cfg.map_size) for _ in range(cfg.n_action_steps)]
    window = {k: torch.stack([frames[0][k]] * cfg.n_obs_steps, dim=1) for k in frames[0]}

    def select_chunk() -> None:
        for f in frames:
            policy.select_action(f)

    def timed_select(safe: bool, checked: bool = True) -> tuple[float, float]:
        policy.config.safe_sampling = safe
        policy.reset()
        policy.select_action(frames[0])  # fills the queues; the next T_a calls form exactly one chunk
        if checked:
            return _timed(select_chunk)
        with _without_value_checks():
            return _timed(select_chunk)

    runs: dict[str, list[tuple[float, float]]] = {
        "chunk": [],
        "select": [],
        "select_safe": [],
        "select_unchecked": [],
        "value_check": [],
        "encode": [],
        "sample": [],
    }
    cond = torch.zeros(1, cfg.n_obs_steps, cfg.cond_dim)
    poses = torch.zeros(1, cfg.n_obs_steps, 3)
    ego_map = frames[0][OBS_EGO_MAP]  # (1, 4, S, S), read only with clearance_input
    with torch.inference_mode():
        policy.predict_action_chunk(window)  # warm-up
        for _ in range(repeats):
            runs["chunk"].append(_timed(lambda: policy.predict_action_chunk(window)))
            runs["select"].append(timed_select(safe=False))
            runs["select_safe"].append(timed_select(safe=True))
            runs["select_unchecked"].append(timed_select(safe=False, checked=False))
            runs["value_check"].append(_timed(lambda: check_observation_values(cfg, frames[0], "perf")))
            runs["encode"].append(_timed(lambda: policy.diffusion.encode_frames(frames[0])))
            runs["sample"].append(
                _timed(lambda: policy.diffusion.generate_actions_from_embeddings(cond, poses, ego_map))
            )

    def med(name: str, i: int) -> float:
        return statistics.median(r[i] for r in runs[name])

    return {
        "n_obs_steps": cfg.n_obs_steps,
        "n_action_steps": cfg.n_action_steps,
        "noise_scheduler_type": cfg.noise_scheduler_type,
        "num_inference_steps": policy.diffusion.num_inference_steps,
        "parameters": parameter_counts(policy),
        "chunk_cpu_ms_select_action": med("select", 1),
        "chunk_wall_ms_select_action": med("select", 0),
        "safe_n_candidates": cfg.safe_n_candidates,
        "chunk_cpu_ms_select_action_safe": med("select_safe", 1),
        "safe_over_plain": med("select_safe", 1) / med("select", 1),
        "chunk_cpu_ms_select_action_unchecked": med("select_unchecked", 1),
        # Paired per repeat (the two runs are adjacent in time), then the median: steadier than a ratio of
        # medians on a shared machine.
        "checked_over_unchecked": statistics.median(
            c[1] / u[1] for c, u in zip(runs["select"], runs["select_unchecked"], strict=True)
        ),
        "value_check_one_frame_cpu_ms": med("value_check", 1),
        "chunk_cpu_ms_predict_action_chunk": med("chunk", 1),
        "chunk_wall_ms_predict_action_chunk": med("chunk", 0),
        "encode_one_frame_cpu_ms": med("encode", 1),
        "sampling_cpu_ms": med("sample", 1),
        "repeats": repeats,
    }


def measure_training(
    preset: str,
    root: Path,
    repo_id: str,
    batch_size: int,
    num_workers: int,
    steps: int,
    repeats: int,
    mp_context: str = "fork",
    seed: int = 0,
) -> dict[str, Any]:
    """Median over ``repeats`` blocks of ``steps`` training steps: samples/s and data-wait share.

    ``mp_context``: DataLoader worker start method (lerobot-train's default is ``spawn``; the presets
    set ``fork``, under which the workers inherit the project's loader patch).
    """
    from lerobot.datasets.factory import resolve_delta_timestamps
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
    from lerobot.policies.factory import make_policy, make_pre_post_processors

    cfg = _config(preset, None)
    meta = LeRobotDatasetMetadata(repo_id, root=root)
    torch.manual_seed(seed)
    policy = make_policy(cfg, ds_meta=meta)
    policy.train()
    pre, _ = make_pre_post_processors(cfg, dataset_stats=meta.stats)
    dataset = LeRobotDataset(repo_id, root=root, delta_timestamps=resolve_delta_timestamps(cfg, meta))
    loader = torch.utils.data.DataLoader(
        dataset,
        batch_size=batch_size,
        shuffle=True,
        num_workers=num_workers,
        drop_last=True,
        persistent_workers=num_workers > 0,
        multiprocessing_context=mp_context if num_workers > 0 else None,
        generator=torch.Generator().manual_seed(seed),
    )
    batches = itertools.cycle(loader) if len(loader) > 0 else None
    if batches is None:
        raise ValueError(f"dataset at {root} has fewer than batch_size={batch_size} samples")
    # The preset's own optimizer and lerobot-train's gradient clipping (the fused Adam is part of the step).
    opt_cfg = cfg.get_optimizer_preset()
    optimizer = opt_cfg.build(policy.parameters())

    def step() -> tuple[float, float]:
        t0 = time.perf_counter()
        batch = next(batches)
        t1 = time.perf_counter()
        loss, _ = policy.forward(pre(batch))
        loss.backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), opt_cfg.grad_clip_norm)
        optimizer.step()
        optimizer.zero_grad()
        return t1 - t0, time.perf_counter() - t0

    # Warm-up, one block: the worker's start and its first reads of the dataset files (2 steps left the
    # first timed block of the cpu preset waiting 23 % of the time for data, the later ones 5-10 %).
    for _ in range(max(2, steps)):
        step()
    rates, shares, step_ms = [], [], []
    for _ in range(repeats):
        timings = [step() for _ in range(steps)]
        wait = sum(w for w, _ in timings)
        total = sum(t for _, t in timings)
        rates.append(batch_size * steps / total)
        shares.append(wait / total)
        step_ms.append(1000 * total / steps)
    return {
        "dataset_frames": meta.total_frames,
        "batch_size": batch_size,
        "num_workers": num_workers,
        "mp_context": mp_context,
        "steps_per_block": steps,
        "repeats": repeats,
        "samples_per_s": statistics.median(rates),
        "data_wait_share": statistics.median(shares),
        "step_ms": statistics.median(step_ms),
        "samples_per_s_runs": rates,
        "data_wait_share_runs": shares,
    }


def _run(args: argparse.Namespace) -> int:
    import lerobot_matt  # noqa: F401  (registers matt_diff; applies the dataset loader patch)

    torch.set_num_threads(args.threads)
    result: dict[str, Any] = {"preset": args.preset, "threads": args.threads}

    def measure(preset: str) -> dict[str, Any]:
        out: dict[str, Any] = {"inference": measure_inference(preset, args.inference_steps, args.repeats)}
        if args.root is not None:
            out["training"] = measure_training(
                preset,
                Path(args.root),
                args.repo_id,
                args.batch_size,
                args.num_workers,
                args.train_steps,
                args.repeats,
                args.mp_context,
            )
        return out

    result.update(measure(args.preset))
    if args.baseline is not None:
        # Same run, same box: speed is reported as a ratio to the baseline preset.
        base = measure(args.baseline)
        result["baseline"] = {"preset": args.baseline, **base}
        inf, binf = result["inference"], base["inference"]
        result["ratios_vs_baseline"] = {
            "chunk_cpu_ms_select_action": inf["chunk_cpu_ms_select_action"]
            / binf["chunk_cpu_ms_select_action"],
        }
        if "training" in base:
            result["ratios_vs_baseline"]["training_samples_per_s"] = (
                result["training"]["samples_per_s"] / base["training"]["samples_per_s"]
            )
    if args.json:
        print(json.dumps(result))
        return 0
    inf = result["inference"]
    print(
        f"matt_diff/{args.preset}: {inf['parameters']['total'] / 1e6:.2f} M parameters; "
        f"{inf['noise_scheduler_type']} x{inf['num_inference_steps']}, "
        f"chunk of {inf['n_action_steps']} actions: "
        f"{inf['chunk_cpu_ms_select_action']:.1f} ms CPU ({inf['chunk_wall_ms_select_action']:.1f} ms wall) "
        f"via select_action, {inf['chunk_cpu_ms_predict_action_chunk']:.1f} ms CPU via predict_action_chunk "
        f"(median of {args.repeats}); safe sampling (N = {inf['safe_n_candidates']}): "
        f"{inf['chunk_cpu_ms_select_action_safe']:.1f} ms CPU, x{inf['safe_over_plain']:.2f} the plain "
        f"chunk; observation value checks: {inf['value_check_one_frame_cpu_ms']:.3f} ms CPU per frame, "
        f"x{inf['checked_over_unchecked']:.3f} the chunk without them"
    )
    if "training" in result:
        tr = result["training"]
        print(
            f"training: {tr['samples_per_s']:.1f} samples/s (batch {tr['batch_size']}, "
            f"{tr['num_workers']} workers), {100 * tr['data_wait_share']:.1f} % of each step waiting for data"
        )
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = subparsers.add_parser("policy", help="MATT-Diff parameters, CPU ms per chunk, training samples/s")
    p.add_argument("--preset", choices=PRESET_NAMES, default="cpu")
    p.add_argument(
        "--baseline", choices=PRESET_NAMES, default=None, help="also measure this preset; report ratios"
    )
    p.add_argument("--inference-steps", type=int, default=None, help="override num_inference_steps")
    p.add_argument("--repeats", type=int, default=5, help="runs; every figure is the median")
    p.add_argument("--threads", type=int, default=1, help="torch threads (the target is for 1)")
    p.add_argument("--root", default=None, help="a built dataset; without it training is not measured")
    p.add_argument("--repo-id", default="local/matt_diff_perf", help="repo_id of the dataset at --root")
    p.add_argument("--batch-size", type=int, default=32)
    p.add_argument("--num-workers", type=int, default=2)
    p.add_argument("--train-steps", type=int, default=10, help="training steps per timed block")
    p.add_argument("--mp-context", choices=("fork", "spawn"), default="fork", help="DataLoader workers")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_run)
