"""``lerobot-matt perf policy``: the JSON it prints and the training measurement on a small dataset."""

import json
from collections.abc import Callable
from pathlib import Path

import pytest
from lerobot.utils.constants import OBS_STATE

from lerobot_matt.cli.main import main
from lerobot_matt.cli.perf_policy import _config, _frame, _synthetic_features, measure_training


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
    assert 0 < inf["value_check_one_frame_cpu_ms"] < inf["encode_one_frame_cpu_ms"]
    # One repeat: the paired ratio is the ratio of the two runs.
    assert inf["checked_over_unchecked"] == pytest.approx(
        inf["chunk_cpu_ms_select_action"] / inf["chunk_cpu_ms_select_action_unchecked"]
    )


def test_value_checks_can_be_switched_off_for_timing() -> None:
    import math

    import torch

    from lerobot_matt.cli.perf_policy import _without_value_checks
    from lerobot_matt.policies.matt_diff.features import check_observation_batch

    cfg = _config("cpu", 2)
    cfg.input_features, cfg.output_features = _synthetic_features(6, cfg.map_size)
    frame = _frame(torch.Generator().manual_seed(0), 6, cfg.map_size)
    frame[OBS_STATE][0, 0] = math.nan
    with _without_value_checks():
        check_observation_batch(cfg, frame, with_time=False, owner="perf")
    with pytest.raises(ValueError, match="NaN"):
        check_observation_batch(cfg, frame, with_time=False, owner="perf")


@pytest.mark.slow
def test_training_measurement(build_tiny_dataset: Callable[..., Path]) -> None:
    root = build_tiny_dataset("local/perf", max_steps=40, source="synthetic")
    tr = measure_training("cpu", root, "local/perf", batch_size=4, num_workers=0, steps=2, repeats=1)
    assert tr["samples_per_s"] > 0 and 0.0 <= tr["data_wait_share"] < 1.0
    assert tr["dataset_frames"] == 40
