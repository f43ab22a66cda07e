from collections.abc import Callable

import pytest

from lerobot_matt.cli.main import main
from lerobot_matt.dataset_builders.config import BuildConfig
from lerobot_matt.dataset_builders.summary import summary_lines


def test_summary_names_experts_maps_noise_and_provenance(built: Callable[..., BuildConfig]) -> None:
    config = built(episodes=3, max_steps=8)
    text = "\n".join(summary_lines(config.root))
    assert "episodes 3, frames 24, fps 10" in text
    assert "observation.ego_map        uint8    (4, 128, 128)" in text
    for expert in ("frontier", "uncertainty", "time"):
        assert f"{expert:<12} procedural: 1" in text
    assert "action noise (DART): action_noise_std 0.0" in text
    assert "rebuild: lerobot-matt build-dataset --repo-id tester/matt_synthetic" in text


def test_info_on_a_folder_without_our_metadata_fails_naming_the_file(tmp_path, capsys) -> None:
    (tmp_path / "meta").mkdir()
    (tmp_path / "meta" / "info.json").write_text("{}")
    with pytest.raises(FileNotFoundError, match=r"matt_build\.json not found"):
        main(["info", "--root", str(tmp_path)])
