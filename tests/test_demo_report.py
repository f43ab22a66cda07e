"""The demo's page and summary, read back from a real (tiny) ``lerobot-matt evaluate`` run."""

from __future__ import annotations

import json
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from lerobot_matt.demo_report import build_report, read_evaluation, read_lerobot_eval
from lerobot_matt.envs.episode_summary import EPISODE_METRICS
from lerobot_matt.envs.world import FloorPlanParams, generate_floor_plan
from lerobot_matt.evaluation.config import EvaluateConfig, parse_methods
from lerobot_matt.evaluation.runner import evaluate


class _Links(HTMLParser):
    """Every src / href of the page, and the tags that carry them."""

    def __init__(self) -> None:
        super().__init__()
        self.refs: list[tuple[str, str]] = []
        self.cells: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        for name, value in attrs:
            if name in ("src", "href") and value is not None:
                self.refs.append((tag, value))

    def handle_data(self, data: str) -> None:
        self.cells.append(data.strip())


@pytest.fixture(scope="module")
def evaluation(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """results.json and figures of ``lerobot-matt evaluate`` with three methods, 1 short episode."""
    root = tmp_path_factory.mktemp("evaluate")
    occ = generate_floor_plan(np.random.default_rng(0), FloorPlanParams(min_side=320, max_side=380))
    map_png = root / "map.png"
    Image.fromarray(np.where(occ.free, 255, 0).astype(np.uint8)).save(map_png)
    cfg = EvaluateConfig(
        map_spec=str(map_png),
        methods=parse_methods("stationary,frontier,never_detect"),
        seeds=(3,),
        max_steps=20,
        out_dir=root / "demo" / "evaluate",
        progress=False,
    )
    evaluate(cfg)
    return cfg.out_dir / "results.json"


def _lerobot_eval_run(folder: Path, videos: int = 1) -> Path:
    """A lerobot-eval output folder in LeRobot 0.6.1's layout, with the episode-metrics log beside it."""
    paths = []
    for i in range(videos):
        video = folder / "videos" / "matt_tracking_0" / f"eval_episode_{i}.mp4"
        video.parent.mkdir(parents=True, exist_ok=True)
        video.write_bytes(b"\x00")
        paths.append(str(video))
    overall = {"pc_success": 50.0, "n_episodes": 2, "avg_sum_reward": -3.0, "video_paths": paths}
    (folder / "eval_info.json").write_text(json.dumps({"per_task": [], "per_group": {}, "overall": overall}))
    # Lines as the env writes them: every EPISODE_METRICS key (values of no consequence here).
    base = {"seed": 1000, **dict.fromkeys(EPISODE_METRICS, 0)}
    lines = [
        {**base, "is_success": True, "nll_per_step": 9.5, "rmse_per_step_px": 2.0},
        {**base, "seed": 1001, "is_success": False, "nll_per_step": 12.9, "rmse_per_step_px": None},
    ]
    (folder / "episode_metrics.jsonl").write_text("".join(json.dumps(x) + "\n" for x in lines))
    return folder / "eval_info.json"


def test_page_links_only_existing_files_by_relative_paths(evaluation: Path) -> None:
    demo = evaluation.parent.parent
    eval_info = _lerobot_eval_run(demo / "lerobot_eval")
    frame = demo / "env_demo.png"
    Image.new("RGB", (8, 8)).save(frame)
    page = demo / "index.html"
    build_report(page, [evaluation], [eval_info], figures=[("stage 1", frame)], links=[("map", frame)])

    parser = _Links()
    parser.feed(page.read_text(encoding="utf-8"))
    assert {tag for tag, _ in parser.refs} >= {"video", "img", "a"}
    for _, ref in parser.refs:
        assert not ref.startswith(("/", "file:", "http")), ref  # opens from disk, moves with the folder
        assert (page.parent / ref).is_file(), ref
    linked = {(page.parent / ref).resolve() for _, ref in parser.refs}
    assert {
        (demo / "lerobot_eval/videos/matt_tracking_0/eval_episode_0.mp4").resolve(),
        (evaluation.parent / "trajectories.png").resolve(),
        (evaluation.parent / "nll_over_time.png").resolve(),
        (demo / "lerobot_eval/episode_metrics.jsonl").resolve(),
    } <= linked
    # The rows are the evaluation's methods, in its order, and the per-episode lines of lerobot-eval.
    assert [c for c in parser.cells if c in ("stationary", "frontier", "never_detect")] == [
        "stationary",
        "frontier",
        "never_detect",
    ]
    assert "pc_success 50 %" in " ".join(parser.cells)
    # Each column says its formula: the lerobot-eval episodes' per-step means, the evaluation's Table.
    assert {"rmse_per_step_px", "nll_per_step", "Table RMSE [px]", "Table NLL", "Table entropy"} <= set(
        parser.cells
    )
    assert "RMSE [px]" not in parser.cells and "rmse" not in parser.cells


def test_page_refuses_to_link_a_missing_file(evaluation: Path, tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match=r"gone\.png"):
        build_report(tmp_path / "index.html", [evaluation], [], figures=[("x", tmp_path / "gone.png")])


def test_summary_is_five_lines_for_three_methods_and_grows_with_the_results(evaluation: Path) -> None:
    demo = evaluation.parent.parent
    eval_info = _lerobot_eval_run(demo / "lerobot_eval_summary")
    lines = build_report(demo / "summary.html", [evaluation], [eval_info])
    assert len(lines) == 5
    assert (
        lines[0].startswith("Video: ") and "eval_episode_0.mp4" in lines[0] and "pc_success 50 %" in lines[0]
    )
    rows = json.loads(evaluation.read_text())["methods"]
    for line, method in zip(lines[1:4], rows, strict=True):
        nll = method["reference_table"]["table_nll"]
        assert line.startswith(method["method"]) and f"Table NLL {nll['mean']:.2f}" in line
    assert "summary.html" in lines[4]

    # A method added to the evaluation (e.g. a shipped checkpoint) is one more row, by itself.
    payload = json.loads(evaluation.read_text())
    payload["methods"].append({**payload["methods"][1], "method": "matt_diff_cpu"})
    extra = demo / "extra" / "results.json"
    extra.parent.mkdir()
    extra.write_text(json.dumps(payload))
    for name in ("results.md", "trajectories.png", "nll_over_time.png"):
        (extra.parent / name).write_bytes((evaluation.parent / name).read_bytes())
    lines = build_report(demo / "extra.html", [extra], [eval_info])
    assert len(lines) == 6 and lines[4].startswith("matt_diff_cpu")
    assert "matt_diff_cpu" in (demo / "extra.html").read_text()


def test_files_of_the_names_before_the_formulas_are_refused_by_name(evaluation: Path, tmp_path: Path) -> None:
    payload = json.loads(evaluation.read_text())
    del payload["format_version"]  # as written before the names said their formula
    old = tmp_path / "old" / "results.json"
    old.parent.mkdir()
    old.write_text(json.dumps(payload))
    with pytest.raises(ValueError, match=r"old/results\.json has format_version None.*--fresh"):
        read_evaluation(old)

    run = tmp_path / "old_eval"
    eval_info = _lerobot_eval_run(run)
    (run / "episode_metrics.jsonl").write_text(
        json.dumps({"seed": 1000, "is_success": True, "rmse": 2.0}) + "\n"
    )
    with pytest.raises(ValueError, match=r"episode_metrics\.jsonl: line 1 lacks \['nll_per_step'"):
        read_lerobot_eval(eval_info)
