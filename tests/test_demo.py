from __future__ import annotations

import json

import numpy as np
from PIL import Image

from lerobot_matt.demo import run_demo


def test_demo_writes_a_frame_and_a_summary(tmp_path) -> None:
    summary = run_demo(tmp_path / "demo", seed=1, steps=40)
    frame = np.asarray(Image.open(summary["render"]))
    w, h = summary["map_size_wh"]
    assert frame.shape == (h, w, 3)
    saved = json.loads((tmp_path / "demo" / "env_demo_metrics.json").read_text())
    assert saved["steps"] == 40 and 0 < saved["explored_fraction"] <= 1
    assert 3 <= saved["n_targets"] <= 6 and np.isfinite(saved["nll_per_step"])
