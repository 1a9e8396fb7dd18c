"""A stock LeRobot policy trained on expert demos runs in `lerobot-eval --env.type=egobridge_pusht`."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import run_cli

from lerobot_egobridge import cli
from lerobot_egobridge.evaluation import evaluate_policy, load_checkpoint, policy_action, protocol_seeds
from lerobot_egobridge.pusht.collect import Variant, write_dataset
from lerobot_egobridge.pusht.config import EgoBridgePushtEnvConfig

pytestmark = pytest.mark.slow

EPISODE_LENGTH = 15


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    """A tiny ACT (no pretrained backbone) trained for 2 steps on 1 triangle expert episode."""
    root = tmp_path_factory.mktemp("pusht_e2e")
    write_dataset(root / "data", "local/pusht_robot", [(Variant("triangle", "white", "original"), 1)], 10000)
    result = run_cli([
        "lerobot-train", "--policy.type=act", "--policy.device=cpu", "--policy.push_to_hub=false",
        "--policy.pretrained_backbone_weights=null", "--policy.dim_model=32", "--policy.n_heads=2",
        "--policy.dim_feedforward=64", "--policy.n_encoder_layers=1", "--policy.n_decoder_layers=1",
        "--policy.chunk_size=4", "--policy.n_action_steps=4", "--policy.use_vae=false",
        "--dataset.repo_id=local/pusht_robot", f"--dataset.root={root / 'data'}", "--dataset.video_backend=pyav",
        f"--output_dir={root / 'train'}", "--steps=2", "--batch_size=2", "--num_workers=0",
        "--log_freq=1", "--save_freq=2", "--wandb.enable=false",
    ])
    assert result.returncode == 0, result.stderr[-6000:]
    return root / "train/checkpoints/last/pretrained_model"


def test_lerobot_eval_runs_on_egobridge_pusht_and_matches_the_protocol_rollout(checkpoint, tmp_path):
    out = tmp_path / "eval"
    result = run_cli([
        "lerobot-eval", f"--policy.path={checkpoint}", "--env.type=egobridge_pusht", "--env.pusher=triangle",
        "--env.background=purple", f"--env.episode_length={EPISODE_LENGTH}", "--eval.n_episodes=2",
        "--eval.batch_size=2", "--eval.use_async_envs=false", "--policy.device=cpu", "--seed=1000",
        f"--output_dir={out}",
    ])
    assert result.returncode == 0, result.stderr[-6000:]
    info = json.loads((out / "eval_info.json").read_text())
    assert info["overall"]["n_episodes"] == 2
    metrics = info["per_task"][0]["metrics"]
    assert all(0.0 <= r <= 1.0 for r in metrics["max_rewards"])
    # The protocol's library rollout on lerobot-eval's seeds (1000, 1001) gives the same episodes.
    env_cfg = EgoBridgePushtEnvConfig(pusher="triangle", background="purple", episode_length=EPISODE_LENGTH)
    ours = evaluate_policy(str(checkpoint), env_cfg, [1000, 1001], batch_size=2)
    assert ours.max_rewards == pytest.approx(metrics["max_rewards"], abs=1e-9)
    assert ours.successes_95 == metrics["successes"]
    assert ours.mean_reward == pytest.approx(info["overall"]["avg_max_reward"], abs=1e-9)


def test_policy_action_takes_the_actions_of_lerobot_evals_rollout(checkpoint):
    """The one-step helper the ViperX benchmarks drive their own env loops with acts as `rollout` does."""
    import torch
    from lerobot.envs.factory import make_env_pre_post_processors
    from lerobot.envs.utils import NEW_ROLLOUT_OPTION
    from lerobot.scripts.lerobot_eval import rollout

    env_cfg = EgoBridgePushtEnvConfig(pusher="triangle", episode_length=EPISODE_LENGTH)
    policy, policy_cfg, pre, post = load_checkpoint(str(checkpoint), env_cfg=env_cfg)
    env_pre, env_post = make_env_pre_post_processors(env_cfg=env_cfg, policy_cfg=policy_cfg)
    vec = env_cfg.create_envs(n_envs=2, use_async_envs=False)[env_cfg.type][0]
    seeds = [1000, 1001]
    try:
        reference = rollout(vec, policy, env_pre, env_post, pre, post, seeds=seeds)["action"]
        policy.reset()
        obs, _ = vec.reset(seed=seeds, options={NEW_ROLLOUT_OPTION: True})
        ours = []
        for _ in range(6):  # past the first chunk of 4: a fresh chunk and actions from the queue
            action = policy_action(policy, vec, obs, env_pre=env_pre, pre=pre, post=post, env_post=env_post)
            ours.append(action)
            obs, *_ = vec.step(action)
    finally:
        vec.close()
    assert reference.shape[1] >= 6
    torch.testing.assert_close(torch.from_numpy(np.stack(ours, axis=1)).to(reference.dtype), reference[:, :6])


def test_eval_pusht_verb_writes_the_protocol_report(checkpoint, tmp_path, capsys):
    report_path = tmp_path / "report.json"
    code = cli.main(["eval-pusht", "--policy-path", str(checkpoint), "--pusher", "triangle", "--t-shape", "mirrored",
                     "--n-seeds", "3", "--batch-size", "2", "--episode-length", str(EPISODE_LENGTH),
                     "--out", str(report_path)])
    assert code == 0
    report = json.loads(report_path.read_text())
    episodes = report["episodes"]
    assert episodes["seeds"] == protocol_seeds(3)
    assert report["n_episodes"] == 3 and report["env"]["t_shape"] == "mirrored"
    assert report["mean_reward"] == pytest.approx(sum(episodes["max_rewards"]) / 3)
    assert report["success_rate"] == pytest.approx(sum(r > 0.9 for r in episodes["max_rewards"]) / 3)
    assert "triangle/white/mirrored: Mean Reward" in capsys.readouterr().out

    code = cli.main(["eval-pusht", "--policy-path", str(tmp_path), "--out", str(tmp_path / "x.json")])
    assert code == 2
    assert f"{tmp_path}: no config.json" in capsys.readouterr().err
    assert not (tmp_path / "x.json").exists()
