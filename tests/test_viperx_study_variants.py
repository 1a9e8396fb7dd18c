"""benchmarks/viperx_study_variants.py: the study's own training command with another alpha or seed, tabled
beside the study's rows."""

from __future__ import annotations

import json
import sys
from dataclasses import asdict

import pytest
from conftest import load_script


@pytest.fixture
def variants(monkeypatch):
    monkeypatch.setitem(sys.modules, "run_study", None)  # load_study registers the study there; undone after
    return load_script("benchmarks/viperx_study_variants.py", "viperx_study_variants", monkeypatch)


def finished_study(study, root, seed: int = 7) -> None:
    """A smoke-scale study folder as run_study leaves it, with made-up numbers for two of its methods."""
    root.mkdir()
    (root / "settings.json").write_text(json.dumps({**asdict(study.SCALES["smoke"]), "seed": seed}))
    cells = {s: {"success_rate": sr, "success_rate_ci": [0.0, 0.9], "n_episodes": 1}
             for s, sr in zip(study.SETTINGS, (0.0, 1.0))}  # fmt: skip
    errors = {s: {"xyz_error_cm": 2.0} for s in study.SETTINGS}
    (root / "results.json").write_text(json.dumps({
        "ours": {"EgoBridge": cells, "Co-train": cells},
        "action_error": {"EgoBridge": errors, "Co-train": errors},
        "training": {"EgoBridge": {"final_log": {"robot_bc": 0.9, "latent_w2": 0.1, "latent_w2_scale_free": 3.0}},
                     "Co-train": {"final_log": {"robot_bc": 0.5}}},
    }))  # fmt: skip
    study.checkpoint(root, "EgoBridge").mkdir(parents=True)  # the alpha it trained with, not the preset's
    (study.checkpoint(root, "EgoBridge") / "config.json").write_text(json.dumps({"alpha": 0.5}))


def fake_steps(study, monkeypatch) -> list:
    calls = []

    def train(out, data, scale, method, seed, extra=()):
        calls.append((out.name, method, seed, extra, sorted(data), scale == study.SCALES["smoke"]))
        study.checkpoint(out, method).mkdir(parents=True)
        alpha = next((float(a.split("=")[1]) for a in extra if a.startswith("--policy.alpha=")), 0.7)
        (study.checkpoint(out, method) / "config.json").write_text(json.dumps({"alpha": alpha}))  # as trained
        return study.checkpoint(out, method)

    monkeypatch.setattr(study, "train", train)
    monkeypatch.setattr(study, "evaluate", lambda out, ckpt, scale, method, setting: {
        "success_rate": 0.5, "success_rate_ci": [0.25, 0.75], "n_episodes": 4})  # fmt: skip
    monkeypatch.setattr(study, "action_error", lambda out, ckpt, data, method, setting: {"xyz_error_cm": 1.25})
    monkeypatch.setattr(study, "training", lambda out, method: {
        "final_log": {"robot_bc": 0.2, "latent_w2": 0.3, "latent_w2_scale_free": 4.0}})  # fmt: skip
    return calls


def test_a_variant_trains_with_the_study_command_plus_its_change_and_is_tabled_after_the_study(variants, tmp_path,
                                                                                                monkeypatch):
    study = variants.load_study()
    root = tmp_path / "smoke"
    finished_study(study, root)
    calls = fake_steps(study, monkeypatch)
    variants.run_variant(study, root, "smoke", "EgoBridge", 0.2, None)
    variants.run_variant(study, root, "smoke", "Co-train", None, 1001)
    demos = ["human", "probe_q012", "probe_q3", "robot"]
    assert calls == [("egobridge_alpha0.2", "EgoBridge", 7, ("--policy.alpha=0.2",), demos, True),
                     ("cotrain_seed1001", "Co-train", 1001, (), demos, True)]  # fmt: skip
    table = variants.write_report(study, root, "smoke")
    rows = [line.split(" | ")[:4] for line in table.splitlines()[2:]]
    assert rows == [["| EgoBridge", "0.5", "7", "study"], ["| Co-train", "0", "7", "study"],
                    ["| Co-train", "0", "1001", "variant"], ["| EgoBridge", "0.2", "7", "variant"]]  # fmt: skip
    variant = next(line for line in table.splitlines() if line.startswith("| EgoBridge | 0.2"))
    assert variant.count("50.0% [25, 75] (4)") == 2 and variant.endswith("| 1.25 | 1.25 | 0.2 | 0.3 (4) |")
    assert table.splitlines()[3].endswith("| 0.5 | - |")  # the study's Co-train: no alignment figures
    assert json.loads((root / "variants" / "variants.json").read_text())[2]["seed"] == 1001
    assert (root / "variants" / "variants.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_refuses_a_folder_of_another_scale_and_a_change_that_changes_nothing(variants, tmp_path, monkeypatch):
    study = variants.load_study()
    root = tmp_path / "smoke"
    finished_study(study, root)
    calls = fake_steps(study, monkeypatch)
    with pytest.raises(SystemExit, match="no alignment term"):
        variants.run_variant(study, root, "smoke", "Target Only", 0.2, None)
    with pytest.raises(SystemExit, match="changes --alpha, --seed or both"):
        variants.run_variant(study, root, "smoke", "EgoBridge", None, None)
    settings = json.loads((root / "settings.json").read_text())
    (root / "settings.json").write_text(json.dumps({**settings, "steps": settings["steps"] + 1}))
    with pytest.raises(SystemExit, match="not a finished study at scale 'smoke'"):
        variants.run_variant(study, root, "smoke", "EgoBridge", 0.2, None)
    assert calls == [] and not (root / "variants").exists()


def test_the_studys_train_passes_the_extra_arguments_to_lerobot_train(variants, tmp_path, monkeypatch):
    study = variants.load_study()
    seen = []
    monkeypatch.setattr(study.study_folder, "train_once", lambda cmd, run_dir, log, timing, stale, steps: seen.append(cmd))
    data = {"robot": tmp_path / "robot", "human": tmp_path / "human"}
    study.train(tmp_path, data, study.SCALES["smoke"], "EgoBridge", 1001, extra=("--policy.alpha=0.2",))
    (cmd,) = seen
    assert cmd[0].endswith("lerobot-train") and "--policy.alpha=0.2" in cmd and "--seed=1001" in cmd
    assert "--policy.alignment=joint_ot" in cmd and f"--policy.human_root={tmp_path / 'human'}" in cmd
