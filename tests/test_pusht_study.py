"""The Push-T study at smoke scale (the README's main job), then stock lerobot-eval on its checkpoint."""

from __future__ import annotations

import json
import sys

import pytest
from conftest import REPO, run_cli

pytestmark = pytest.mark.slow


def test_smoke_study_writes_the_table_the_plot_and_an_evaluable_checkpoint(tmp_path):
    study = [sys.executable, str(REPO / "examples/pusht_sim/run_study.py"), "--scale", "smoke",
             "--out", str(tmp_path), "--workers", "2"]
    out = tmp_path / "smoke"
    wrong = run_cli(study + ["--methods", "EgoBridge,Nope"])
    assert wrong.returncode == 2 and "unknown method(s) ['Nope']" in wrong.stderr and not out.exists()
    # a subset first (how two processes share two cores): its results, no table yet
    part = run_cli(study + ["--methods", "Target Only"], timeout=1500)
    assert part.returncode == 0, part.stdout[-3000:] + part.stderr[-3000:]
    assert "rerun without --methods" in part.stdout and not (out / "results.json").exists()
    assert [p.name for p in (out / "train").iterdir()] == ["target_only"]
    assert len(list((out / "eval").glob("target_only__*.json"))) == 3

    # the folder holds cells of one set of settings: a resume at others is refused, nothing touched
    other = run_cli(study + ["--seed", "7"])
    assert other.returncode == 1 and "made with other settings (seed differ)" in other.stderr
    # the rest by two one-thread workers sharing the cells
    result = run_cli(study + ["--jobs", "2"], timeout=1500)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert "train/target_only" not in result.stdout  # found done, not trained again
    for method in ("egobridge", "cotrain", "standard_ot", "mmd"):  # each cell claimed by exactly one worker
        assert result.stdout.count(f"--output_dir={out / 'train' / method}") == 1, result.stdout[-3000:]
    for method in ("EgoBridge", "Cotrain", "Standard OT", "MMD"):
        assert result.stdout.count(f"evaluating {method} on ") == 3, result.stdout[-3000:]
    assert sorted(p.name for p in (out / "train").iterdir()) == ["cotrain", "egobridge", "mmd", "standard_ot",
                                                                 "target_only"]  # fmt: skip
    summary = json.loads((out / "results.json").read_text())
    methods = ["EgoBridge", "Target Only", "Cotrain", "Standard OT", "MMD"]
    settings = ["In-distribution", "Purple Bg", "Purple Bg + Mirrored T"]
    assert list(summary["ours"]) == methods
    for method in methods:
        assert list(summary["ours"][method]) == settings
        for cell in summary["ours"][method].values():
            assert cell["n_episodes"] == 2 and 0.0 <= cell["mean_reward"] <= 1.0 and 0.0 <= cell["success_rate"] <= 1.0
    assert summary["paper"]["EgoBridge"]["In-distribution"]["mean_reward"] == 0.7605
    results_md = (out / "results.md").read_text()
    table = results_md.split("## Alignment")[0]
    assert table.count("\n| ") == 7 and "(paper 0.7605 \\| 53.00%)" in table and "| Hold still (reference) |" in table
    for cell in [*(c for per in summary["ours"].values() for c in per.values()), *summary["hold_still"].values()]:
        assert cell["mean_reward_ci"][0] <= cell["mean_reward"] <= cell["mean_reward_ci"][1]
        assert cell["success_rate_ci"][0] <= cell["success_rate"] <= cell["success_rate_ci"][1]
    assert all(summary["training"][m]["steps_per_s"] > 0 for m in methods)
    assert (out / "results.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the alignment evidence of EgoBridge vs Co-train sits beside the table
    assert list(summary["alignment"]) == ["EgoBridge", "Cotrain"] and "## Alignment" in results_md
    assert all((out / "alignment" / f).is_file() for f in ("metrics.json", "tsne.png", "knn.png", "pairing.png"))
    # the human-co-trained runs saw the human dataset, target-only did not
    assert "egobridge co-training" in (out / "train_egobridge.log").read_text()
    assert "egobridge co-training" not in (out / "train_target_only.log").read_text()

    ckpt = out / "train/egobridge/checkpoints/last/pretrained_model"
    evaluated = run_cli(["lerobot-eval", f"--policy.path={ckpt}", "--env.type=egobridge_pusht", "--env.pusher=triangle",
                         "--env.episode_length=10", "--eval.n_episodes=2", "--eval.batch_size=2",
                         "--eval.use_async_envs=false", "--policy.device=cpu", f"--output_dir={tmp_path / 'eval'}"])
    assert evaluated.returncode == 0, evaluated.stderr[-4000:]
    info = json.loads((tmp_path / "eval" / "eval_info.json").read_text())
    assert info["overall"]["n_episodes"] == 2
