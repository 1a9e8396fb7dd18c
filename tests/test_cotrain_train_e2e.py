"""Stock ``lerobot-train`` end to end, in a subprocess, with the plugin installed."""

from __future__ import annotations

import json
import re

import pytest
import torch
from conftest import REPO, run_cli, train_args

pytestmark = pytest.mark.slow


def _step_logs(output: str) -> list[dict[str, float]]:
    """The numeric key:value pairs of every 'step:N ...' log line."""
    logs = []
    for line in output.splitlines():
        if " step:" not in line:
            continue
        pairs = re.findall(r"(\w+):(-?[\d.]+(?:e[-+]?\d+)?)", "step:" + line.split(" step:", 1)[1])
        logs.append({k: float(v) for k, v in pairs})
    return logs


def _train(data, out, *extra, human="human"):
    result = run_cli(train_args(data, out, "--steps=2", "--save_freq=2", *extra, human=human))
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-6000:]
    return result.stdout + result.stderr


@pytest.mark.parametrize(
    ("alignment", "pairing", "human"),
    [("joint_ot", "dtw", "human"), ("joint_ot", "mse", "human_chunks"), ("ot", "dtw", "human"), ("mmd", "dtw", "human"),
     ("none", "dtw", "human")],
)
def test_lerobot_train_cotrains_every_alignment_mode(synthetic_data, tmp_path, alignment, pairing, human):
    output = _train(synthetic_data, tmp_path / "out", f"--policy.alignment={alignment}",
                    f"--policy.pairing={pairing}", human=human)
    assert "egobridge co-training: robot local/robot" in output
    logs = _step_logs(output)
    assert len(logs) == 2
    for log in logs:
        assert {"loss", "robot_bc", "human_bc", "latent_w2"} <= set(log)
        assert ("align_loss" in log) == (alignment != "none")
        assert ("pair_agreement" in log) == (alignment == "joint_ot")
    config = json.loads((tmp_path / "out/checkpoints/last/pretrained_model/config.json").read_text())
    assert config["type"] == "egobridge" and config["alignment"] == alignment
    assert config["human_features"]["observation.human.action"]["shape"] == [6]


def test_target_only_without_human_dataset(synthetic_data, tmp_path):
    output = _train(synthetic_data, tmp_path / "out", human=None)
    assert "egobridge co-training" not in output
    logs = _step_logs(output)
    assert len(logs) == 2 and all("robot_bc" in log and "human_bc" not in log for log in logs)


@pytest.mark.parametrize("human", ["human", None])
def test_frame_caches_fill_after_the_policy_and_optimizer_are_built(synthetic_data, tmp_path, human):
    """A setting that breaks the policy, its processors or its optimizer fails before minutes of decoding."""
    output = _train(synthetic_data, tmp_path / "out", "--policy.cache_frames=true", human=human)
    built = output.index("Creating optimizer and scheduler")
    assert built < output.index("caching local/robot")
    if human:
        assert built < output.index("caching local/human")
    assert len(_step_logs(output)) == 2


def test_checkpoint_reloads_with_per_embodiment_normalisation_and_acts(synthetic_data, tmp_path):
    from lerobot.datasets import LeRobotDataset
    from lerobot.policies.factory import make_pre_post_processors

    from lerobot_egobridge.policy.modeling_egobridge import EgoBridgePolicy

    _train(synthetic_data, tmp_path / "out")
    ckpt = tmp_path / "out/checkpoints/last/pretrained_model"
    policy = EgoBridgePolicy.from_pretrained(ckpt)
    pre, post = make_pre_post_processors(policy.config, pretrained_path=str(ckpt))
    human = LeRobotDataset("local/human", root=synthetic_data["human"])
    human_norm = next(s for s in pre.steps if getattr(s, "normalize_observation_keys", None))
    torch.testing.assert_close(
        human_norm._tensor_stats["observation.human.action"]["mean"],
        torch.as_tensor(human.meta.stats["action"]["mean"], dtype=torch.float32),
    )
    robot = LeRobotDataset("local/robot", root=synthetic_data["robot"])
    frame = robot[0]
    obs = {k: v for k, v in frame.items() if k.startswith("observation.")}
    policy.reset()
    actions = [post(policy.select_action(pre(dict(obs)))) for _ in range(3)]
    assert all(a.shape == (1, 14) and torch.isfinite(a).all() for a in actions)
    # the postprocessor maps back to robot units: |a - mean| stays within a few robot stds
    mean = torch.as_tensor(robot.meta.stats["action"]["mean"])
    std = torch.as_tensor(robot.meta.stats["action"]["std"])
    assert ((actions[0][0] - mean).abs() / (std + 1e-6)).max() < 50

    # acting settings change on a trained checkpoint, as --policy.<field>= does for lerobot-eval, and are checked
    from lerobot_egobridge.evaluation import load_checkpoint

    ensembling = {"n_action_steps": 1, "temporal_ensemble_coeff": 0.01}
    acting, acting_cfg, acting_pre, acting_post = load_checkpoint(str(ckpt), ds_meta=robot.meta, policy_overrides=ensembling)
    assert (acting_cfg.n_action_steps, acting_cfg.temporal_ensemble_coeff) == (1, 0.01) and acting._ensemble is not None
    acting.reset()
    chunk = acting.predict_action_chunk(acting_pre(dict(obs)))
    torch.testing.assert_close(acting_post(acting.select_action(acting_pre(dict(obs)))), acting_post(chunk[:, 0]))
    with pytest.raises(ValueError, match="n_action_steps=1"):
        load_checkpoint(str(ckpt), ds_meta=robot.meta, policy_overrides={"temporal_ensemble_coeff": 0.01})

    # --resume picks the co-training up where it stopped (data order included)
    resumed = run_cli(["lerobot-train", f"--config_path={ckpt / 'train_config.json'}", "--resume=true", "--steps=3"])
    output = resumed.stdout + resumed.stderr
    assert resumed.returncode == 0, output[-6000:]
    assert "Resuming data order at epoch 0, sample 8" in output
    logs = _step_logs(output)
    assert [log["step"] for log in logs] == [3.0] and "human_bc" in logs[0]


def test_stock_policy_trains_unchanged_with_the_plugin_installed(synthetic_data, tmp_path):
    result = run_cli([
        "lerobot-train", "--policy.type=act", "--policy.device=cpu", "--policy.push_to_hub=false",
        "--policy.pretrained_backbone_weights=null", "--policy.dim_model=32", "--policy.n_heads=2",
        "--policy.dim_feedforward=64", "--policy.n_encoder_layers=1", "--policy.n_decoder_layers=1",
        "--policy.chunk_size=4", "--policy.n_action_steps=4", "--policy.use_vae=false",
        "--dataset.repo_id=local/robot", f"--dataset.root={synthetic_data['robot']}",
        f"--output_dir={tmp_path / 'out'}", "--steps=2", "--batch_size=2", "--num_workers=0",
        "--log_freq=1", "--save_freq=2", "--wandb.enable=false",
    ])
    assert result.returncode == 0, result.stderr[-6000:]
    output = result.stdout + result.stderr
    assert "egobridge" not in output
    assert len(_step_logs(output)) == 2


def test_accelerate_two_processes_each_draw_their_own_batches(synthetic_data, tmp_path):
    """Two gloo ranks on CPU. Only rank 0 logs; rank 1 co-trains too, else DDP (which expects every
    parameter, human stems included, to get a gradient on every rank) fails at step 2. That the
    ranks' batches are disjoint is checked on accelerate's own BatchSamplerShard in test_cotrain."""
    out = tmp_path / "out"
    args = train_args(synthetic_data, out, "--steps=2", "--save_freq=2")[1:]
    result = run_cli(
        ["accelerate", "launch", "--multi_gpu", "--num_processes=2", "--num_machines=1", "--mixed_precision=no",
         "--dynamo_backend=no", "-m", "lerobot.scripts.lerobot_train", *args],
        env={"ACCELERATE_USE_CPU": "1"},
    )
    output = result.stdout + result.stderr
    assert result.returncode == 0, output[-6000:]
    assert "Effective batch size: 4 x 2 = 8" in output
    assert "egobridge co-training: robot local/robot" in output
    logs = _step_logs(output)
    assert len(logs) == 2 and all("human_bc" in log and "align_loss" in log for log in logs)
    assert (out / "checkpoints/last/pretrained_model/model.safetensors").is_file()


def test_bad_human_dataset_fails_at_start_up_with_one_clear_message(synthetic_data, tmp_path):
    result = run_cli(train_args(synthetic_data, tmp_path / "out", "--steps=1",
                                "--policy.ego_camera=observation.images.wrist_left"))
    assert result.returncode != 0
    assert "human dataset local/human: no ego camera 'observation.images.wrist_left'" in result.stderr
    assert "Creating policy" not in result.stderr  # it failed before building anything
    assert not (tmp_path / "out" / "checkpoints").exists()
    assert REPO.is_dir()


def test_fine_tuning_from_a_checkpoint_keeps_conditioned_stats_and_the_human_normalisers(synthetic_data, tmp_path):
    """``--policy.path`` (not a resume): LeRobot hands the new dataset's raw stats to the checkpoint's
    normaliser steps by registry name; egobridge builds its pipeline anew from them instead."""
    from lerobot.datasets import LeRobotDataset
    from lerobot.policies.factory import make_pre_post_processors

    from lerobot_egobridge.policy.modeling_egobridge import EgoBridgePolicy
    from lerobot_egobridge.policy.processor_egobridge import condition_state_stats

    _train(synthetic_data, tmp_path / "out", "--policy.state_std_floor=0.9")  # a floor every stats file feels
    ckpt = tmp_path / "out/checkpoints/last/pretrained_model"
    tuned = run_cli([
        "lerobot-train", f"--policy.path={ckpt}", "--policy.state_std_floor=0.5", "--dataset.repo_id=local/robot",
        f"--dataset.root={synthetic_data['robot']}", f"--output_dir={tmp_path / 'tuned'}", "--steps=2",
        "--save_freq=2", "--batch_size=2", "--num_workers=0", "--wandb.enable=false", "--policy.device=cpu",
    ])  # fmt: skip
    assert tuned.returncode == 0, tuned.stdout[-3000:] + tuned.stderr[-6000:]
    assert "egobridge co-training: robot local/robot" in tuned.stdout + tuned.stderr  # the human data came along
    tuned_ckpt = tmp_path / "tuned/checkpoints/last/pretrained_model"
    policy = EgoBridgePolicy.from_pretrained(tuned_ckpt)
    assert policy.config.state_std_floor == 0.5
    pre, _ = make_pre_post_processors(policy.config, pretrained_path=str(tuned_ckpt))
    robot = LeRobotDataset("local/robot", root=synthetic_data["robot"])
    human = LeRobotDataset("local/human", root=synthetic_data["human"])
    features = {**policy.config.input_features, **policy.config.human_features}
    expected = condition_state_stats({**robot.meta.stats, "observation.human.state": human.meta.stats["observation.state"]},
                                     features, 0.5, policy.config.state_freeze_ratio)  # fmt: skip
    norm, human_norm = [s for s in pre.steps if hasattr(s, "_tensor_stats")]
    for key in ("observation.state", "observation.human.state"):
        torch.testing.assert_close(norm._tensor_stats[key]["std"], torch.as_tensor(expected[key]["std"]).float())
    assert set(human_norm.features) == {"observation.human.action"}
    torch.testing.assert_close(
        human_norm._tensor_stats["observation.human.action"]["mean"],
        torch.as_tensor(human.meta.stats["action"]["mean"], dtype=torch.float32),
    )
    frame = robot[0]  # the robot action target is z-scored once
    out = pre({k: v for k, v in frame.items() if k.startswith("observation.") or k == "action"})
    mean, std = (torch.as_tensor(robot.meta.stats["action"][s], dtype=torch.float32) for s in ("mean", "std"))
    torch.testing.assert_close(out["action"][0], (frame["action"] - mean) / (std + 1e-8), rtol=1e-4, atol=1e-4)
