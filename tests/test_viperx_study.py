"""The ViperX quadrant (behaviour generalisation) study at smoke scale: files, JSON layout, resumability."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from conftest import REPO, load_script, run_cli

from lerobot_egobridge.evaluation import DEMO_SEED

METHODS = ["EgoBridge", "Co-train", "Target Only", "MSE pairing"]
SETTINGS = ["Held-out quadrant 3", "Seen quadrants 0-2"]


def check_smoke_outputs(out: Path) -> None:
    summary = json.loads((out / "results.json").read_text())
    assert summary["scale"] == "smoke"
    assert summary["robot_quadrants"] == [0, 1, 2] and summary["human_quadrants"] == [0, 1, 2, 3]
    assert summary["held_out_quadrant"] == 3
    assert list(summary["ours"]) == METHODS and list(summary["action_error"]) == METHODS
    for method in METHODS:
        assert list(summary["ours"][method]) == SETTINGS
        for setting, quadrants in zip(SETTINGS, ([3], [0, 1, 2])):
            cell = summary["ours"][method][setting]
            assert cell["n_episodes"] == 1 and 0.0 <= cell["success_rate"] <= 1.0 and cell["quadrants"] == quadrants
            lo, hi = cell["success_rate_ci"]
            assert lo <= cell["success_rate"] <= hi and hi - lo > 0.5  # Wilson, n = 1: wide, never [p, p]
            assert 1 <= cell["mean_steps"] <= summary["settings"]["episode_length"]
            error = summary["action_error"][method][setting]
            assert error["n_episodes"] == 1 and error["n_frames"] > 0 and error["xyz_error_cm"] >= 0.0
        assert summary["training"][method]["train_wall_s"] > 0
        assert "robot_bc" in summary["training"][method]["final_log"]
    table = (out / "results.md").read_text().split("## Alignment")[0]
    assert table.count("\n| ") == 1 + len(METHODS)  # header + one row per method
    assert (out / "results.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert list(summary["alignment"]) == ["EgoBridge", "Co-train"] and "## Alignment" in (out / "results.md").read_text()
    assert all((out / "alignment" / f).is_file() for f in ("metrics.json", "tsne.png", "knn.png", "pairing.png"))
    # the two co-trained runs saw the human dataset, target-only did not; only EgoBridge aligned
    assert "egobridge co-training" in (out / "train_egobridge.log").read_text()
    assert "egobridge co-training" in (out / "train_cotrain.log").read_text()
    assert "egobridge co-training" not in (out / "train_target_only.log").read_text()
    for aligned in ("EgoBridge", "MSE pairing"):
        assert {"align_loss", "latent_w2", "latent_w2_scale_free"} <= set(summary["training"][aligned]["final_log"])
    assert "align_loss" not in summary["training"]["Co-train"]["final_log"]
    assert "--policy.pairing=mse" in json.loads((out / "train" / "mse_pairing.time.json").read_text())["command"]
    assert summary["paper"]["MSE pairing"] == {"drawer_sr": 0.14, "behaviour_generalisation_sr": 0.17}
    # no robot training demo is in the held-out quadrant; the probe demos are in theirs
    import pandas as pd

    def tasks(name: str) -> set[str]:
        return set(pd.read_parquet(out / "data" / name / "meta" / "tasks.parquet").index)

    assert tasks("robot") and not any(t.endswith("/q3") for t in tasks("robot"))
    assert tasks("probe_q3") == {"quadrants/robot/q3"}
    assert all(t.startswith("quadrants/human/") for t in tasks("human"))
    for ckpt in (out / "train").glob("*/checkpoints/last/pretrained_model"):
        assert (ckpt / "config.json").is_file()


@pytest.mark.slow
def test_smoke_study_writes_table_plot_and_json_and_resumes(tmp_path):
    cmd = [sys.executable, str(REPO / "examples/viperx_quadrants/run_study.py"), "--scale", "smoke",
           "--out", str(tmp_path)]
    result = run_cli(cmd + ["--jobs", "2"], timeout=1200)  # two workers share the cells
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    out = tmp_path / "smoke"
    check_smoke_outputs(out)
    # the human demos come from seeds of their own, not the robot's scenes replayed
    human = next(line for line in result.stdout.splitlines() if "--embodiment human" in line)
    assert f"--seed {DEMO_SEED + 20_000}" in human and f"--seed {DEMO_SEED} " not in human + " "
    assert len(list((out / "train").glob("*/checkpoints/last/pretrained_model"))) == len(METHODS)

    # a second run finds every step done: nothing is collected, trained or evaluated again
    stamps = {p: p.stat().st_mtime for p in (out / "eval").glob("*.json")}
    again = run_cli(cmd, timeout=600)
    assert again.returncode == 0, again.stdout[-3000:] + again.stderr[-3000:]
    assert "$ " not in again.stdout and "evaluating" not in again.stdout
    assert {p: p.stat().st_mtime for p in (out / "eval").glob("*.json")} == stamps
    check_smoke_outputs(out)


def test_a_worker_evaluates_a_finished_checkpoint_before_starting_the_next_training(tmp_path, monkeypatch):
    study = load_script("examples/viperx_quadrants/run_study.py", "viperx_run_study", monkeypatch)
    done = []

    def train(out, data, scale, method, seed):
        done.append(("train", method))
        study.checkpoint(out, method).mkdir(parents=True)

    monkeypatch.setattr(study, "train", train)
    monkeypatch.setattr(study, "evaluate", lambda out, ckpt, scale, method, setting: done.append(("eval", method)))
    monkeypatch.setattr(study, "action_error", lambda out, ckpt, data, method, setting: done.append(("error", method)))
    (tmp_path / "claims").mkdir()
    study.work(tmp_path, {}, study.SCALES["smoke"], seed=0)
    per_method = 1 + 2 * len(SETTINGS)  # its training, then an evaluation and an action error per setting
    assert [m for _, m in done] == [m for m in ("EgoBridge", "Co-train", "MSE pairing", "Target Only")
                                    for _ in range(per_method)]
    assert [kind for kind, _ in done[:per_method]] == ["train", "eval", "error", "eval", "error"]
