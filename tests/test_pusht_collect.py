"""`collect-pusht` / `collect-pusht-mixture` write LeRobotDatasets that stock LeRobot loads."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_egobridge import cli
from lerobot_egobridge.pusht.env import EgoBridgePushTEnv


@pytest.fixture
def run(monkeypatch):
    """``lerobot-egobridge`` (the real ``cli.main``: parsing, EgoBridgeError -> exit 2)."""
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    return cli.main


def _load(repo_id, root):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset(repo_id, root=root, video_backend="pyav")


def test_collect_writes_a_dataset_whose_actions_replay_to_success(run, tmp_path):
    out = tmp_path / "robot"
    code = run(["collect-pusht", "--pusher", "triangle", "--background", "purple", "--t-shape", "mirrored",
                "--episodes", "1", "--out", str(out), "--repo-id", "local/robot", "--workers", "1", "--seed", "10000"])
    assert code == 0
    assert not list(tmp_path.glob(".robot.*"))  # the temp dir is gone
    ds = _load("local/robot", out)
    assert ds.fps == 10 and ds.num_episodes == 1
    assert ds.features["observation.image"]["dtype"] == "video"
    assert ds.features["observation.image"]["shape"] == (96, 96, 3)
    assert ds.features["observation.image"]["names"] == ["height", "width", "channels"]
    assert ds.features["observation.image"]["info"]["video.codec"] == "h264"
    assert ds.features["observation.image"]["info"]["video.pix_fmt"] == "yuv444p"
    assert ds.features["observation.state"]["shape"] == (2,) and ds.features["action"]["shape"] == (2,)
    assert list(ds.meta.tasks.index) == ["triangle/purple/mirrored"]

    # The recorded actions, replayed on the same seed, give the recorded states and images and end in success.
    env = EgoBridgePushTEnv(pusher="triangle", background="purple", t_shape="mirrored", obs_type="pixels_agent_pos")
    obs, _ = env.reset(seed=10000)
    n = ds.num_frames
    terminated = False
    for i in range(n):
        frame = ds[i]
        np.testing.assert_allclose(frame["observation.state"].numpy(), obs["agent_pos"], rtol=1e-6)
        decoded = frame["observation.image"].permute(1, 2, 0).numpy()
        assert np.abs(decoded - obs["pixels"] / 255.0).mean() < 0.005  # near-lossless: what eval renders
        assert not terminated
        obs, _, terminated, _, info = env.step(frame["action"].numpy().astype(np.float64))
    assert terminated and info["is_success"]


def test_collect_refuses_an_existing_target_and_leaves_it_untouched(run, tmp_path, capsys):
    out = tmp_path / "taken"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    code = run(["collect-pusht", "--pusher", "circle", "--episodes", "1", "--out", str(out), "--repo-id", "local/x"])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"lerobot-egobridge collect-pusht: error: {out}: already exists (pass --overwrite to replace it)"]
    assert [p.name for p in out.iterdir()] == ["keep.txt"]


def test_collect_that_cannot_reach_the_episode_count_writes_nothing(run, tmp_path, monkeypatch, capsys):
    from lerobot_egobridge.pusht import collect as collect_pusht

    real_rollout = collect_pusht.rollout_expert

    def never_succeeds(job):
        seed, _, images, states, actions = real_rollout(job)
        return seed, False, images, states, actions

    # Same rollouts, every one reported failed: the dataset must not appear.
    monkeypatch.setattr(collect_pusht, "rollout_expert", never_succeeds)
    monkeypatch.setattr(collect_pusht, "ATTEMPTS_PER_EPISODE", 1)
    out = tmp_path / "none"
    code = run(["collect-pusht", "--pusher", "circle", "--episodes", "1", "--out", str(out), "--repo-id", "local/x",
                "--workers", "1"])
    assert code == 2
    assert "circle/white/original: the expert solved only 0 of 1 seeds from 10000" in capsys.readouterr().err
    assert not out.exists() and not list(tmp_path.iterdir())


def test_mixture_builds_robot_and_four_variant_human_datasets(run, tmp_path):
    out = tmp_path / "mix"
    code = run(["collect-pusht-mixture", "--out", str(out), "--scale", "0.01", "--workers", "2"])
    assert code == 0
    robot = _load("egobridge/pusht_robot", out / "robot")
    human = _load("egobridge/pusht_human", out / "human")
    assert robot.num_episodes == 1 and list(robot.meta.tasks.index) == ["triangle/white/original"]
    assert human.num_episodes == 4
    assert sorted(human.meta.tasks.index) == sorted(
        ["circle/white/original", "circle/purple/original", "circle/purple/mirrored", "circle/white/mirrored"]
    )
    # One episode per variant, in the paper's order.
    tasks = [human[int(i)]["task"] for i in human.meta.episodes["dataset_from_index"]]
    assert tasks == ["circle/white/original", "circle/purple/original", "circle/purple/mirrored", "circle/white/mirrored"]
