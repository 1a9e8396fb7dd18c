"""`collect-viperx`: expert demos written as LeRobotDatasets in the converters' layout."""

from __future__ import annotations

import argparse
import os
from concurrent.futures import Future
from functools import partial
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "osmesa")  # before anything imports mujoco

import numpy as np
import pytest

from lerobot_egobridge.cli import viperx as cli_viperx
from lerobot_egobridge.datasets.rollouts import RolloutPool
from lerobot_egobridge.errors import EgoBridgeError
from lerobot_egobridge.viperx.scene import headless_gl_available

needs_gl = pytest.mark.skipif(not headless_gl_available(), reason="no headless OpenGL (set MUJOCO_GL=egl or osmesa)")


def _run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser()
    cli_viperx.add_parser(parser.add_subparsers())
    args = parser.parse_args(["collect-viperx", *argv])
    return args.func(args)


def _load(root: Path, repo_id: str):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset(repo_id, root=root)


@needs_gl
def test_collect_robot_dataset(tmp_path: Path) -> None:
    from lerobot_egobridge.viperx.env import ViperXEnv
    from lerobot_egobridge.viperx.rig import viperx_fk

    out = tmp_path / "robot"
    argv = ["--embodiment", "robot", "--quadrants", "1", "--episodes", "1", "--out", str(out)]
    assert _run([*argv, "--repo-id", "local/vx_robot", "--height", "24", "--width", "32"]) == 0
    ds = _load(out, "local/vx_robot")
    assert ds.fps == 50 and ds.num_episodes == 1
    feats = ds.meta.features
    for cam in ("ego", "wrist_left", "wrist_right"):
        assert feats[f"observation.images.{cam}"]["dtype"] == "video"
        assert tuple(feats[f"observation.images.{cam}"]["shape"]) == (24, 32, 3)
    for key in ("observation.state", "action", "action.joints"):
        assert tuple(feats[key]["shape"]) == (14,)
    table = ds.hf_dataset.with_format("numpy")
    action, joints = np.stack(table["action"]), np.stack(table["action.joints"])
    # `action` is the ego-frame cartesian command; `action.joints` is what IK made of it.
    env = ViperXEnv(obs_type="state")
    for side, k in (("left", 0), ("right", 7)):
        fk_xyz = (env.ego_from_base[side] @ viperx_fk(joints[:, k : k + 6].astype(float)))[:, :3, 3]
        assert np.abs(fk_xyz - action[:, k : k + 3]).max() < 1e-3
    np.testing.assert_array_equal(action[:, [6, 13]], joints[:, [6, 13]])  # same gripper command
    assert ds.meta.tasks.index.tolist() == ["quadrants/robot/q1"]
    frame = ds[10]
    assert frame["observation.images.ego"].shape == (3, 24, 32)
    assert float(frame["observation.images.ego"].std()) > 0.02
    # The stored frames are what the env renders, as a policy sees it in lerobot-eval: a lossy
    # codec's artefacts (crf 30, 4:2:0) would be a training-only input the policy can learn to need.
    from lerobot_egobridge.evaluation import DEMO_SEED

    # episode 0 is DEMO_SEED's: the expert solves that scene in q1 (were it to fail, collect moves to the next seed)
    obs, _ = ViperXEnv(quadrants=(1,), observation_height=24, observation_width=32).reset(
        seed=DEMO_SEED, options={"quadrant": 1}
    )
    for cam in ("ego", "wrist_left", "wrist_right"):
        assert feats[f"observation.images.{cam}"]["info"]["video.pix_fmt"] == "yuv444p"
        stored = ds[0][f"observation.images.{cam}"].permute(1, 2, 0).numpy()
        assert np.abs(stored - obs["pixels"][cam] / 255.0).mean() < 0.005, cam


@needs_gl
def test_collect_human_dataset(tmp_path: Path) -> None:
    out = tmp_path / "human"
    argv = ["--embodiment", "human", "--quadrants", "0,3", "--episodes", "2", "--out", str(out)]
    assert _run([*argv, "--repo-id", "local/vx_human", "--height", "24", "--width", "32"]) == 0
    ds = _load(out, "local/vx_human")
    assert ds.num_episodes == 2
    assert set(ds.meta.features) >= {"observation.images.ego", "observation.state", "action"}
    assert "observation.images.wrist_left" not in ds.meta.features
    assert sorted(ds.meta.tasks.index) == ["quadrants/human/q0", "quadrants/human/q3"]
    table = ds.hf_dataset.with_format("numpy")
    state, action = np.stack(table["observation.state"]), np.stack(table["action"])
    episode = np.asarray(table["episode_index"])
    first = episode == 0
    # A floating hand reaches its commanded position within one step.
    np.testing.assert_allclose(state[first][1:], action[first][:-1], atol=1e-5)
    assert not list(tmp_path.glob(".human.partial-*"))  # temp folder cleaned up
    # by default human demos start from seeds of their own (DEMO_SEED + 20000), not the robot's scenes
    from lerobot_egobridge.evaluation import DEMO_SEED
    from lerobot_egobridge.viperx.env import ViperXEnv
    from lerobot_egobridge.viperx.experts import run_expert_episode

    replay = []
    env = ViperXEnv(embodiment="human", obs_type="state")
    assert run_expert_episode(env, DEMO_SEED + 20_000, {"quadrant": 0}, on_step=lambda o, a, i: replay.append(a))
    np.testing.assert_array_equal(np.array(replay), action[first])


@needs_gl
def test_rollouts_in_processes_write_what_one_process_writes(tmp_path: Path) -> None:
    """--workers 2 (spawned rollout processes, results written in order) against the one-process loop."""
    tables = []
    for workers in (1, 2):
        out = tmp_path / f"w{workers}"
        argv = ["--embodiment", "robot", "--quadrants", "0,2", "--episodes", "3", "--out", str(out),
                "--repo-id", "local/vx", "--height", "24", "--width", "32", "--workers", str(workers)]  # fmt: skip
        assert _run(argv) == 0
        ds = _load(out, "local/vx")
        table = ds.hf_dataset.with_format("numpy")
        tables.append({key: np.stack(table[key]) for key in ("episode_index", "observation.state", "action")})
        tables[-1]["tasks"] = sorted(ds.meta.tasks.index)
        tables[-1]["last_ego"] = ds[len(ds) - 1]["observation.images.ego"].numpy()
    assert tables[0]["tasks"] == tables[1]["tasks"] == ["quadrants/robot/q0", "quadrants/robot/q2"]
    for key in ("episode_index", "observation.state", "action", "last_ego"):
        np.testing.assert_array_equal(tables[0][key], tables[1][key], err_msg=key)


class _RecordingPool(RolloutPool):
    """The real pool with its one worker, this process: a try rolls out when its result is fetched (so the test's
    fake expert applies) and a cancelled one never does. Records the tries submitted and those rolled out."""

    def __init__(self, make_rollout, name: str) -> None:
        self.submitted: list[tuple] = []
        self.futures: list[Future] = []
        self.ran: list[tuple] = []

        def recorded():
            rollout = make_rollout()

            def run(job):
                self.ran.append(job)
                return rollout(job)

            return run

        super().__init__(1, recorded, name)

    def submit(self, job):
        self.submitted.append(job)
        self.futures.append(super().submit(job))
        return self.futures[-1]


@pytest.fixture
def fake_expert(monkeypatch: pytest.MonkeyPatch):
    """The expert fails the scenes of ``failing`` (a set the test fills); a kept episode's first state holds its
    seed and quadrant. Returns (failing, pools made)."""
    from lerobot_egobridge.viperx import collect as collect_module

    failing: set[int] = set()

    def frames(env, seed, quadrant, perturb):
        if seed in failing:
            return None
        state = np.zeros(14, dtype=np.float32)
        state[:2] = seed, quadrant
        cams = {f"observation.images.{c}": np.zeros((8, 8, 3), np.uint8) for c in ("ego", "wrist_left", "wrist_right")}
        return [{**cams, "observation.state": state, "action": state, "action.joints": state, "task": "t"}
                for _ in range(2)]  # fmt: skip

    pools: list[_RecordingPool] = []
    monkeypatch.setattr(collect_module, "episode_frames", frames)

    def pool(workers, env_kwargs, name):
        pools.append(_RecordingPool(partial(collect_module._SceneRollouts, env_kwargs), name))
        return pools[-1]

    monkeypatch.setattr(collect_module, "rollout_pool", pool)
    monkeypatch.setattr("lerobot_egobridge.viperx.env.ViperXEnv", lambda **kw: argparse.Namespace(close=lambda: None))
    return failing, pools


def test_a_failed_try_cancels_the_tries_run_ahead_so_seeds_and_quadrants_follow_the_one_process_rule(
    tmp_path: Path, fake_expert
) -> None:
    from lerobot_egobridge.viperx.collect import collect

    failing, pools = fake_expert
    failing |= {10001, 10002, 10005}
    expected, kept, seed = [], 0, 10000  # the rule, written out: try t has seed 10000 + t, the next kept one's quadrant
    while kept < 5:
        if seed not in failing:
            expected.append((seed, (0, 1, 2)[kept % 3]))
            kept += 1
        seed += 1
    for workers in (1, 3):
        out = tmp_path / f"w{workers}"
        assert collect(out, "local/fake", "quadrants", "robot", 5, (0, 1, 2), 10000, 8, 8, workers=workers) == 8
        first = np.stack(_load(out, "local/fake").hf_dataset.with_format("numpy")["observation.state"])[::2, :2]
        assert [(int(s), int(q)) for s, q in first] == expected, workers
    for pool in pools:  # tries ran ahead (one for one worker, three for three); those after a failure were cancelled
        assert len(pool.ran) == 8 < len(pool.submitted)
        assert all(f.cancelled() for job, f in zip(pool.submitted, pool.futures) if job not in pool.ran)


def test_giving_up_is_the_same_with_processes_and_leaves_nothing(tmp_path: Path, fake_expert) -> None:
    from lerobot_egobridge.viperx.collect import collect

    failing, _ = fake_expert
    failing |= set(range(10001, 10100))  # only the first scene is solved
    for workers in (1, 3):
        out = tmp_path / f"w{workers}"
        with pytest.raises(EgoBridgeError, match=r"w\d: the robot expert solved only 1 of 6 quadrants episodes"):
            collect(out, "local/fake", "quadrants", "robot", 2, (0, 1), 10000, 8, 8, workers=workers)
        assert not out.exists() and not list(tmp_path.glob(f".w{workers}.partial-*"))


def test_collect_rejects_bad_input(tmp_path: Path) -> None:
    with pytest.raises(SystemExit):
        _run(["--embodiment", "robot", "--quadrants", "0,7", "--episodes", "1", "--out", "x", "--repo-id", "a/b"])
    existing = tmp_path / "taken"
    existing.mkdir()
    with pytest.raises(EgoBridgeError, match="already exists"):
        _run(["--embodiment", "human", "--episodes", "1", "--out", str(existing), "--repo-id", "a/b"])
    with pytest.raises(EgoBridgeError, match="quadrants"):
        _run(["--task", "relay", "--embodiment", "human", "--quadrants", "0", "--episodes", "1", "--out",
              str(tmp_path / "r"), "--repo-id", "a/b"])  # fmt: skip
    assert not (tmp_path / "r").exists()
    with pytest.raises(EgoBridgeError, match="perturb-std"):
        _run(["--embodiment", "human", "--episodes", "1", "--out", str(tmp_path / "h"), "--repo-id", "a/b",
              "--perturb-std", "0.01"])  # fmt: skip
    for bad in ("-0.01", "nan", "inf"):
        with pytest.raises(EgoBridgeError, match="perturb-std"):
            _run(["--embodiment", "robot", "--episodes", "1", "--out", str(tmp_path / "n"), "--repo-id", "a/b",
                  "--perturb-std", bad])  # fmt: skip
    assert not (tmp_path / "h").exists() and not (tmp_path / "n").exists()


@needs_gl
@pytest.mark.slow
def test_collected_demos_train_and_lerobot_eval_runs(tmp_path: Path) -> None:
    """collect-viperx -> lerobot-train (tiny egobridge, 2 steps) -> lerobot-eval --env.type=egobridge_viperx."""
    import json

    from conftest import REPO, run_cli

    data = tmp_path / "robot"
    argv = ["--embodiment", "robot", "--quadrants", "0", "--episodes", "1", "--out", str(data), "--repo-id", "local/vx"]
    assert _run([*argv, "--height", "24", "--width", "32"]) == 0
    train = run_cli(
        [
            "lerobot-train",
            f"--config_path={REPO / 'configs' / 'policy' / 'egobridge_tiny.json'}",
            "--dataset.repo_id=local/vx",
            f"--dataset.root={data}",
            f"--output_dir={tmp_path / 'train'}",
            "--steps=2",
            "--save_freq=2",
        ]
    )
    assert train.returncode == 0, train.stderr[-3000:]
    evaluation = run_cli(
        [
            "lerobot-eval",
            f"--policy.path={tmp_path / 'train' / 'checkpoints' / 'last' / 'pretrained_model'}",
            "--env.type=egobridge_viperx",
            "--env.observation_height=24",
            "--env.observation_width=32",
            "--env.episode_length=4",
            "--env.quadrants=[3]",
            "--eval.n_episodes=2",
            "--eval.batch_size=2",
            "--policy.device=cpu",
            f"--output_dir={tmp_path / 'eval'}",
        ]
    )
    assert evaluation.returncode == 0, evaluation.stderr[-3000:]
    overall = json.loads((tmp_path / "eval" / "eval_info.json").read_text())["overall"]
    assert overall["n_episodes"] == 2
    assert overall["pc_success"] == 0.0  # 2 training steps and 4 env steps: cannot have placed the cube


def test_cli_reports_bad_output_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from lerobot_egobridge.cli import main

    taken = tmp_path / "taken"
    taken.mkdir()
    argv = ["collect-viperx", "--embodiment", "robot", "--episodes", "1", "--out", str(taken), "--repo-id", "a/b"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and str(taken) in err and "already exists" in err
