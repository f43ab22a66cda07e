"""``lerobot-matt perf policy``: the JSON it prints and the training measurement on a small dataset."""

import json
from collections.abc import Callable
from pathlib import Path

import pytest

from lerobot_matt.cli.main import main
from lerobot_matt.cli.perf_policy import measure_training


def test_inference_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        main(["perf", "policy", "--preset", "cpu", "--repeats", "1", "--inference-steps", "2", "--json"]) == 0
    )
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    inf = result["inference"]
    assert result["preset"] == "cpu" and inf["num_inference_steps"] == 2
    params = inf["parameters"]
    assert params["total"] == sum(params[k] for k in ("map_encoder", "target_encoder", "fusion", "unet"))
    assert 0 < inf["encode_one_frame_cpu_ms"] < inf["chunk_cpu_ms_select_action"]


def test_training_measurement(build_tiny_dataset: Callable[..., Path]) -> None:
    root = build_tiny_dataset("local/perf", max_steps=40, source="synthetic")
    tr = measure_training("cpu", root, "local/perf", batch_size=4, num_workers=0, steps=2, repeats=1)
    assert tr["samples_per_s"] > 0 and 0.0 <= tr["data_wait_share"] < 1.0
    assert tr["dataset_frames"] == 40
