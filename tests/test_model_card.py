"""The shipped model's Hub card: what a push would upload (the Hub intercepted), its drift against the
committed README.md, and the export step's refusals."""

from __future__ import annotations

import json
import re
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import huggingface_hub
import pytest
import yaml
from huggingface_hub import CommitInfo, ModelCard, RepoUrl

from lerobot_matt.model_card import (
    CARD,
    EVAL_RESULTS,
    LICENSE,
    SHIP_BUILD,
    SHIP_PRESET,
    ModelCardError,
    build_card,
    write_card,
)
from lerobot_matt.pretrained import SHIPPED_MATT_DIFF, main

REPO = SHIPPED_MATT_DIFF.parents[1]


def _front_matter(card_text: str) -> dict[str, Any]:
    match = re.match(r"---\n(.*?)\n---\n", card_text, re.DOTALL)
    assert match, card_text[:200]
    data = yaml.safe_load(match.group(1))
    assert isinstance(data, dict)
    return data


def _model_index_values(front: dict[str, Any]) -> dict[str, float]:
    (entry,) = front["model-index"]
    (result,) = entry["results"]
    return {m["type"]: m["value"] for m in result["metrics"]}


def _model_row(results: dict[str, Any]) -> dict[str, Any]:
    return next(m for m in results["methods"] if m["method"] == "matt_diff_safe")


@pytest.fixture
def exported_copy(tmp_path: Path) -> Callable[[], Path]:
    """A copy of the shipped folder, as the export step leaves it, outside the repository."""

    def make() -> Path:
        folder = tmp_path / f"copy{len(list(tmp_path.iterdir()))}" / SHIPPED_MATT_DIFF.name
        shutil.copytree(SHIPPED_MATT_DIFF, folder)
        return folder

    return make


class _FakeHub:
    """``HfApi.create_repo`` / ``upload_folder`` recorded instead of sent: what would be uploaded."""

    def __init__(self) -> None:
        self.created: list[dict[str, Any]] = []
        self.files: dict[str, bytes] = {}
        self.upload: dict[str, Any] = {}

    def create_repo(self, api: Any, repo_id: str, **kwargs: Any) -> RepoUrl:
        self.created.append({"repo_id": repo_id, **kwargs})
        return RepoUrl(f"https://huggingface.co/{repo_id}")

    def upload_folder(self, api: Any, *, folder_path: str | Path, **kwargs: Any) -> CommitInfo:
        self.upload = kwargs
        root = Path(folder_path)
        self.files = {p.relative_to(root).as_posix(): p.read_bytes() for p in root.rglob("*") if p.is_file()}
        return CommitInfo(
            commit_url=f"https://huggingface.co/{kwargs['repo_id']}/commit/{'0' * 40}",
            commit_message=kwargs["commit_message"],
            commit_description="",
            oid="0" * 40,
        )


@pytest.fixture
def fake_hub(monkeypatch: pytest.MonkeyPatch) -> _FakeHub:
    hub = _FakeHub()
    monkeypatch.setattr(
        huggingface_hub.HfApi, "create_repo", lambda api, repo_id, **kw: hub.create_repo(api, repo_id, **kw)
    )
    monkeypatch.setattr(
        huggingface_hub.HfApi, "upload_folder", lambda api, **kw: hub.upload_folder(api, **kw)
    )

    def no_commit(*args: Any, **kwargs: Any) -> None:
        raise AssertionError("create_commit must not be reached: upload_folder is intercepted")

    monkeypatch.setattr(huggingface_hub.HfApi, "create_commit", no_commit)
    return hub


def test_push_to_hub_uploads_the_folder_with_our_card(fake_hub: _FakeHub) -> None:
    from lerobot_matt.policies.matt_diff.modeling_matt_diff import MattDiffPolicy

    policy = MattDiffPolicy.from_pretrained(SHIPPED_MATT_DIFF)
    policy.config.pretrained_path = SHIPPED_MATT_DIFF  # what --policy.path sets
    url = policy.push_to_hub("someone/matt_diff_cpu")

    assert url.oid == "0" * 40
    assert fake_hub.created == [{"repo_id": "someone/matt_diff_cpu", "private": None, "exist_ok": True}]
    assert fake_hub.upload["repo_id"] == "someone/matt_diff_cpu" and fake_hub.upload["repo_type"] == "model"
    shipped = {p.name for p in SHIPPED_MATT_DIFF.iterdir() if p.is_file()}
    assert set(fake_hub.files) == shipped and {CARD, EVAL_RESULTS, "policy_preprocessor.json"} <= shipped
    assert fake_hub.files["model.safetensors"] == (SHIPPED_MATT_DIFF / "model.safetensors").read_bytes()

    text = fake_hub.files[CARD].decode("utf-8")
    flat = " ".join(text.split())
    front = _front_matter(text)
    assert front["library_name"] == "lerobot" and front["pipeline_tag"] == "robotics"
    assert front["license"] == LICENSE
    assert {"lerobot", "robotics", "diffusion-policy", "matt-diff", "active-target-tracking"} <= set(
        front["tags"]
    )
    train = json.loads((SHIPPED_MATT_DIFF / "train_config.json").read_text())
    assert front["datasets"] == [train["dataset"]["repo_id"]]

    results = json.loads((SHIPPED_MATT_DIFF / EVAL_RESULTS).read_text())
    row = _model_row(results)
    values = _model_index_values(front)
    assert values["table_rmse_px"] == row["reference_table"]["table_rmse_px"]["mean"]
    assert values["table_nll"] == row["reference_table"]["table_nll"]["mean"]
    assert values["table_entropy"] == row["reference_table"]["table_entropy"]["mean"]
    assert values["rmse_per_step_px"] == row["paper_episode"]["rmse_per_step_px"]["mean"]
    assert values["explored_fraction"] == row["behaviour"]["explored_fraction"]["mean"]

    # The commands load the pushed repository.
    assert "lerobot-eval --policy.path=someone/matt_diff_cpu --env.type=matt_tracking" in flat
    assert "hf download someone/matt_diff_cpu --local-dir matt_diff_cpu" in flat
    assert "lerobot-matt evaluate --map $MAPS/evaluation_map.png" in flat

    # huggingface_hub reads it back as a model card (its model-index parsed into EvalResults).
    card = ModelCard(text)
    assert str(card) == text
    assert card.data.library_name == "lerobot" and card.data.model_name == SHIPPED_MATT_DIFF.name
    parsed = {r.metric_type: r.metric_value for r in card.data.eval_results}
    assert parsed == values
    assert all(r.dataset_name.startswith("evaluation_map.png, 20 episodes") for r in card.data.eval_results)


def test_push_refuses_a_policy_that_is_not_the_folders_model(fake_hub: _FakeHub) -> None:
    import torch

    from lerobot_matt.policies.matt_diff.modeling_matt_diff import MattDiffPolicy

    policy = MattDiffPolicy.from_pretrained(SHIPPED_MATT_DIFF)
    with pytest.raises(ModelCardError, match="pass model_dir="):
        policy.push_to_hub("someone/matt_diff_cpu")
    with torch.no_grad():
        next(iter(policy.parameters())).add_(1.0)
    with pytest.raises(ModelCardError, match="is not the model of"):
        policy.push_to_hub("someone/matt_diff_cpu", model_dir=SHIPPED_MATT_DIFF)
    assert fake_hub.created == [] and fake_hub.files == {}


def test_the_committed_card_is_what_the_export_step_writes(exported_copy: Callable[[], Path]) -> None:
    assert str(build_card(SHIPPED_MATT_DIFF)) == (SHIPPED_MATT_DIFF / CARD).read_text(encoding="utf-8")
    # The export step itself, on a copy: README.md from the copied results, which arrive byte for byte.
    folder = exported_copy()
    results = folder.parent / "results.json"
    (folder / EVAL_RESULTS).rename(results)
    (folder / CARD).unlink()
    main([str(folder), "--card-only", "--results", str(results)])
    assert (folder / EVAL_RESULTS).read_bytes() == (SHIPPED_MATT_DIFF / EVAL_RESULTS).read_bytes()
    assert (folder / CARD).read_text(encoding="utf-8") == str(build_card(folder))
    assert "20 episodes (seeds 57-76), reference protocol" in (folder / CARD).read_text(encoding="utf-8")


def test_the_card_states_both_formulas_and_the_limits() -> None:
    text = " ".join((SHIPPED_MATT_DIFF / CARD).read_text(encoding="utf-8").split())  # wrapping aside
    results = json.loads((SHIPPED_MATT_DIFF / EVAL_RESULTS).read_text())
    row, frontier = _model_row(results), next(m for m in results["methods"] if m["method"] == "frontier")
    table = row["reference_table"]["table_rmse_px"]
    assert f"{table['mean']:.3f} ± {table['std']:.3f} [{table['ci_low']:.3f}, {table['ci_high']:.3f}]" in text
    explored, f_explored = (m["behaviour"]["explored_fraction"]["mean"] for m in (row, frontier))
    assert f"It explores {explored:.2f} of the free space where the frontier expert" in text
    assert f"explores {f_explored:.2f}" in text
    assert "`table_rmse_px`" in text and "`rmse_per_step_px`" in text
    assert "lerobot-eval --policy.path=pretrained/matt_diff_cpu" in text and "/tmp" not in text


def test_stale_or_foreign_results_are_refused_by_name(exported_copy: Callable[[], Path]) -> None:
    folder = exported_copy()
    (folder / EVAL_RESULTS).unlink()
    with pytest.raises(ModelCardError, match=r"(?s)no eval_results\.json.*lerobot-matt evaluate"):
        build_card(folder)
    with pytest.raises(SystemExit, match=r"no eval_results\.json"):
        main([str(folder), "--card-only"])

    results = json.loads((SHIPPED_MATT_DIFF / EVAL_RESULTS).read_text())
    other = json.loads(json.dumps(results))
    for method in other["meta"]["methods"]:
        if "weights_sha256" in method:
            method["weights_sha256"] = "0" * 64  # e.g. the weights before a retraining
    stale = folder.parent / "stale.json"
    stale.write_text(json.dumps(other))
    with pytest.raises(ModelCardError, match=r"holds 0 'matt_diff_safe' rows of the weights"):
        write_card(folder, stale)

    old = json.loads(json.dumps(results))
    del old["format_version"]
    stale.write_text(json.dumps(old))
    with pytest.raises(ModelCardError, match="format_version None"):
        write_card(folder, stale)

    short = json.loads(json.dumps(results))
    short["meta"]["seeds"] = short["meta"]["seeds"][:4]
    stale.write_text(json.dumps(short))
    with pytest.raises(ModelCardError, match=r"was run with \{'seeds'"):
        write_card(folder, stale)

    config = json.loads((folder / "config.json").read_text())
    config["safe_n_candidates"] = 4
    (folder / "config.json").write_text(json.dumps(config))
    shutil.copyfile(SHIPPED_MATT_DIFF / EVAL_RESULTS, folder / EVAL_RESULTS)
    with pytest.raises(ModelCardError, match=r"changed since .*\['safe_n_candidates'\]"):
        build_card(folder)


def test_the_card_describes_the_make_ship_recipe() -> None:
    recipe = (REPO / "Makefile").read_text().split("\nship:", 1)[1]
    flat = " ".join(recipe.replace("\\\n", " ").split())
    build = " ".join(SHIP_BUILD.replace("\\\n", " ").split())
    assert build.replace("lerobot-matt", "$(BIN)/lerobot-matt").replace("outputs/ship", "$(SHIP)") in flat
    assert f"--config_path={SHIP_PRESET}" in flat
    license_text = (REPO / "LICENSE").read_text()
    assert LICENSE == "apache-2.0" and "Apache License" in license_text and "Version 2.0" in license_text
