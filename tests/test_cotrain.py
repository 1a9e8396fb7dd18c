"""CoTrainingDataset / CoTrainingSampler / processors on real (tiny) LeRobotDatasets."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
import torch
from lerobot.datasets import EpisodeAwareSampler, LeRobotDataset

from lerobot_egobridge.cotrain import CoTrainingDataset, CoTrainingError, CoTrainingSampler, resample_chunk
from lerobot_egobridge.cotrain.dataset import load_human_dataset
from lerobot_egobridge.policy.configuration_egobridge import human_key

K = 8
EGO = "observation.images.ego"


def _robot(data) -> LeRobotDataset:
    return LeRobotDataset("local/robot", root=data["robot"], delta_timestamps={"action": [i / 10 for i in range(K)]},
                          return_uint8=True)


def _human(data, name="human") -> LeRobotDataset:
    return load_human_dataset(f"local/{name}", str(data[name]), episodes=None, chunk_size=K, video_backend=None,
                              tolerance_s=1e-4)


def test_resample_chunk_is_linear_and_never_fills_missing_samples():
    chunk = torch.tensor([[0.0], [1.0], [2.0], [3.0]])
    pad = torch.tensor([False, False, True, False])
    out, out_pad = resample_chunk(chunk, pad, 7)  # positions 0, .5, 1, 1.5, 2, 2.5, 3
    torch.testing.assert_close(out[:, 0], torch.tensor([0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0]))
    assert out_pad.tolist() == [False, False, False, True, True, True, False]


def test_items_pair_a_robot_frame_with_a_human_frame(synthetic_data):
    robot, human = _robot(synthetic_data), _human(synthetic_data)
    co = CoTrainingDataset(robot, human, ego_camera=EGO, chunk_size=K)
    item = co[(5, 11)]
    torch.testing.assert_close(item["action"], robot[5]["action"])
    h = human[11]
    torch.testing.assert_close(item[human_key("action")], h["action"])
    torch.testing.assert_close(item[human_key(EGO)], h[EGO])
    torch.testing.assert_close(item[human_key("observation.state")], h["observation.state"])
    assert item[human_key("action")].shape == (K, 6) and item[human_key("action_is_pad")].shape == (K,)
    assert human_key("observation.images.wrist_left") not in item
    # the human's stats join the robot's under the human namespace; robot stats untouched
    np.testing.assert_allclose(co.meta.stats[human_key("action")]["mean"], human.meta.stats["action"]["mean"])
    np.testing.assert_allclose(co.meta.stats["action"]["mean"], robot.meta.stats["action"]["mean"])
    assert human_key(EGO) in co.meta.camera_keys and co.meta.fps == robot.meta.fps


def test_precomputed_human_chunks_are_resampled_to_k(synthetic_data):
    human = _human(synthetic_data, "human_chunks")
    co = CoTrainingDataset(_robot(synthetic_data), human, ego_camera=EGO, chunk_size=K)
    raw = human[12]  # episode 0, frame 12 of 18: the last samples run past the end
    item = co[(0, 12)]
    expected, expected_pad = resample_chunk(raw["action"], raw["action_is_pad"].bool(), K)
    torch.testing.assert_close(item[human_key("action")], expected)
    assert item[human_key("action_is_pad")].tolist() == expected_pad.tolist()
    assert expected_pad.any() and not expected_pad.all()
    torch.testing.assert_close(item[human_key("action")][0], raw["action"][0])
    torch.testing.assert_close(item[human_key("action")][-1], raw["action"][-1])


def test_human_without_ego_camera_fails_naming_dataset_and_key(synthetic_data):
    with pytest.raises(CoTrainingError, match=r"human dataset local/human: no ego camera 'observation.images.top'"):
        CoTrainingDataset(_robot(synthetic_data), _human(synthetic_data), ego_camera="observation.images.top",
                          chunk_size=K)


def test_missing_human_root_fails_naming_dataset(tmp_path):
    with pytest.raises(CoTrainingError, match=r"human dataset local/nope: root .*nope does not exist"):
        load_human_dataset("local/nope", str(tmp_path / "nope"), episodes=None, chunk_size=K, video_backend=None,
                           tolerance_s=1e-4)


def _co_sampler(n_robot_eps=(0, 10, 25), human_bounds=((0, 7), (7, 30)), seed=3, window=1) -> CoTrainingSampler:
    robot = EpisodeAwareSampler(list(n_robot_eps[:-1]), list(n_robot_eps[1:]), shuffle=True, seed=seed)
    return CoTrainingSampler(robot, [a for a, _ in human_bounds], [b for _, b in human_bounds], seed=seed,
                             window=window)


def test_sampler_is_seeded_and_uses_every_human_frame_each_human_epoch():
    a, b = _co_sampler(), _co_sampler()
    stream_a = [pair for _ in range(3) for pair in a]
    stream_b = [pair for _ in range(3) for pair in b]
    assert stream_a == stream_b
    humans = [h for _, h in stream_a]
    n_h = 30
    for start in range(0, len(humans) - n_h + 1, n_h):
        assert sorted(humans[start : start + n_h]) == list(range(n_h))
    robots = [r for r, _ in stream_a[:25]]
    assert sorted(robots) == list(range(25))
    assert stream_a != [pair for _ in range(3) for pair in _co_sampler(seed=4)]


def test_sampler_resumes_sample_exactly():
    full = _co_sampler()
    stream = [pair for _ in range(2) for pair in full]
    resumed = _co_sampler()
    resumed.load_state_dict({"epoch": 1, "start_index": 7})
    assert list(resumed) == stream[25 + 7 :]


def test_accelerate_sharding_gives_ranks_disjoint_balanced_batches():
    from accelerate.data_loader import BatchSamplerShard
    from torch.utils.data import BatchSampler

    shards = []
    for rank in range(2):
        sampler = _co_sampler(n_robot_eps=(0, 40, 96), window=8)
        epochs = [list(BatchSamplerShard(BatchSampler(sampler, 4, False), num_processes=2, process_index=rank))
                  for _ in range(4)]  # 4 robot epochs of 96 frames = 12 human epochs of 30: many boundaries
        shards.append([batch for epoch in epochs for batch in epoch])
    assert len(shards[0]) == len(shards[1]) == 48
    for step in range(48):
        r0, r1 = shards[0][step], shards[1][step]
        assert len(r0) == len(r1) == 4  # each rank: 4 robot + 4 human samples
        assert not {r for r, _ in r0} & {r for r, _ in r1}
        assert not {h for _, h in r0} & {h for _, h in r1}


def test_human_tensors_survive_the_preprocessor_with_human_stats(synthetic_data):
    from lerobot.utils.feature_utils import dataset_to_policy_features

    from lerobot_egobridge.policy.configuration_egobridge import EgoBridgeConfig
    from lerobot_egobridge.policy.processor_egobridge import make_egobridge_pre_post_processors

    human = _human(synthetic_data)
    co = CoTrainingDataset(_robot(synthetic_data), human, ego_camera=EGO, chunk_size=K)
    cfg = EgoBridgeConfig(chunk_size=K, n_action_steps=K, device="cpu")
    features = dataset_to_policy_features(co.meta.features)
    cfg.input_features = {k: v for k, v in features.items() if k != "action"}
    cfg.output_features = {"action": features["action"]}
    cfg.human_features = co.human_policy_features()
    pre, _ = make_egobridge_pre_post_processors(cfg, dataset_stats=co.meta.stats)
    batch = torch.utils.data.default_collate([co[(i, 3 * i)] for i in range(4)])
    for cam in co.meta.camera_keys:
        batch[cam] = batch[cam].float() / 255.0
    raw_action, raw_state = batch[human_key("action")].clone(), batch[human_key("observation.state")].clone()
    out = pre(batch)
    stats = human.meta.stats
    torch.testing.assert_close(
        out[human_key("action")],
        ((raw_action - torch.as_tensor(stats["action"]["mean"])) / (torch.as_tensor(stats["action"]["std"]) + 1e-8)).float(),
        rtol=1e-4, atol=1e-4,
    )
    torch.testing.assert_close(
        out[human_key("observation.state")],
        ((raw_state - torch.as_tensor(stats["observation.state"]["mean"]))
         / (torch.as_tensor(stats["observation.state"]["std"]) + 1e-8)).float(),
        rtol=1e-4, atol=1e-4,
    )
    assert human_key("action_is_pad") in out and human_key(EGO) in out


def test_a_one_step_human_chunk_cannot_be_resampled(tmp_path, synthetic_data):
    from lerobot_egobridge.datasets.synthetic import make_human_dataset

    make_human_dataset(tmp_path / "h1", "local/h1", episodes=1, frames=4, precomputed_chunks=1, use_videos=False)
    human = load_human_dataset("local/h1", str(tmp_path / "h1"), episodes=None, chunk_size=K, video_backend=None,
                               tolerance_s=1e-4)
    with pytest.raises(CoTrainingError, match=r"human dataset local/h1: 'action' chunk of 1 step\(s\) cannot be"):
        CoTrainingDataset(_robot(synthetic_data), human, ego_camera=EGO, chunk_size=K)


def test_unplaceable_action_layout_fails_naming_dataset_and_key():
    from lerobot.configs.types import FeatureType, PolicyFeature

    from lerobot_egobridge.cotrain.train_hook import _check_action_mapping
    from lerobot_egobridge.policy.configuration_egobridge import EgoBridgeConfig

    cfg = EgoBridgeConfig()
    cfg.human_features = {human_key("action"): PolicyFeature(FeatureType.ACTION, (4,))}
    with pytest.raises(CoTrainingError, match=r"human dataset local/h: key 'action': .*4-d human action onto the 14-d"):
        _check_action_mapping(cfg, 14, "local/h")
    _check_action_mapping(cfg, 4, "local/h")  # equal sizes: identity, accepted
    assert cfg.output_features == {}  # the check leaves the config as it found it


def test_hook_returns_lerobots_own_objects_for_every_other_run():
    from types import SimpleNamespace

    from lerobot_egobridge.cotrain.train_hook import _datasets_hook, _processors_hook, _sampler_hook
    from lerobot_egobridge.policy.configuration_egobridge import EgoBridgeConfig

    sentinel = (object(), None)
    hooked = _datasets_hook(lambda cfg: sentinel)
    assert hooked(SimpleNamespace(policy=SimpleNamespace(type="act"))) is sentinel
    assert hooked(SimpleNamespace(policy=EgoBridgeConfig())) is sentinel  # egobridge without a human dataset
    made = _sampler_hook(lambda *a, **k: ("stock", a, k))([0], [5], shuffle=True, seed=1)
    assert made == ("stock", ([0], [5]), {"shuffle": True, "seed": 1})
    processors = _processors_hook(lambda cfg, **k: ("stock", cfg, k))
    act, ego, stats = SimpleNamespace(type="act"), EgoBridgeConfig(), {"action": {}}
    for cfg, kwargs in [(act, {"pretrained_path": "ckpt", "dataset_stats": stats}),  # another policy's fine-tune
                        (ego, {"pretrained_path": "ckpt"}),  # a resume: the checkpoint's pipeline as stored
                        (ego, {"pretrained_path": None, "dataset_stats": stats})]:  # a first training  # fmt: skip
        assert processors(cfg, **kwargs) == ("stock", cfg, kwargs)


def test_a_fine_tune_builds_its_processors_anew_with_lerobot_trains_rename_map(synthetic_data):
    from lerobot.policies.factory import make_pre_post_processors
    from lerobot.processor import NormalizerProcessorStep, RenameObservationsProcessorStep
    from lerobot.utils.feature_utils import dataset_to_policy_features

    from lerobot_egobridge.cotrain.train_hook import _processors_hook
    from lerobot_egobridge.policy.configuration_egobridge import EgoBridgeConfig
    from lerobot_egobridge.policy.processor_egobridge import condition_state_stats

    co = CoTrainingDataset(_robot(synthetic_data), _human(synthetic_data), ego_camera=EGO, chunk_size=K)
    cfg = EgoBridgeConfig(chunk_size=K, n_action_steps=K, device="cpu", state_std_floor=0.9)
    features = dataset_to_policy_features(co.meta.features)
    cfg.input_features = {k: v for k, v in features.items() if k != "action"}
    cfg.output_features = {"action": features["action"]}
    cfg.human_features = co.human_policy_features()
    rename = {"observation.images.top": EGO}
    overrides = {"rename_observations_processor": {"rename_map": rename},  # what lerobot-train passes, in part
                 "normalizer_processor": {"features": {**cfg.input_features, **cfg.output_features}}}  # fmt: skip
    pre, _ = _processors_hook(make_pre_post_processors)(
        cfg, pretrained_path="/no/such/checkpoint", pretrained_revision=None, dataset_stats=co.meta.stats,
        preprocessor_overrides=overrides,
    )  # built from the config and the stats: the path is never read
    assert [s.rename_map for s in pre.steps if isinstance(s, RenameObservationsProcessorStep)] == [rename]
    norm, human_norm = [s for s in pre.steps if isinstance(s, NormalizerProcessorStep)]
    assert human_key("observation.state") in norm.features and set(human_norm.features) == {human_key("action")}
    expected = condition_state_stats(co.meta.stats, {**cfg.input_features, **cfg.human_features}, 0.9, cfg.state_freeze_ratio)
    torch.testing.assert_close(norm._tensor_stats["observation.state"]["std"],
                               torch.as_tensor(expected["observation.state"]["std"]).float())  # fmt: skip


def test_padded_human_samples_are_held_not_left_as_nan():
    from lerobot_egobridge.cotrain import hold_padded_steps

    chunk = torch.tensor([[float("nan")], [1.0], [float("nan")], [3.0], [9.0]])
    pad = torch.tensor([True, False, True, False, True])
    torch.testing.assert_close(hold_padded_steps(chunk, pad)[:, 0], torch.tensor([1.0, 1.0, 1.0, 3.0, 3.0]))
    assert torch.equal(hold_padded_steps(chunk, torch.ones(5, dtype=torch.bool)), torch.zeros(5, 1))


def test_a_study_folder_keeps_its_settings_and_reports_are_never_torn(tmp_path, monkeypatch):
    import json
    import re
    from pathlib import Path

    from lerobot_egobridge.cotrain.study_folder import pin_settings
    from lerobot_egobridge.datasets.atomic import write_json
    from lerobot_egobridge.errors import EgoBridgeError

    pin_settings(tmp_path, {"steps": 4000, "n_seeds": 100, "speed": (1.3, 2.0)})
    pin_settings(tmp_path, {"steps": 4000, "n_seeds": 100, "speed": (1.3, 2.0)})  # a resume with the same settings
    with pytest.raises(EgoBridgeError, match=rf"{re.escape(str(tmp_path))}: made with other settings \(n_seeds, "
                                             r"steps differ\)"):  # fmt: skip
        pin_settings(tmp_path, {"steps": 500, "n_seeds": 20, "speed": (1.3, 2.0)})
    assert json.loads((tmp_path / "settings.json").read_text()) == {"steps": 4000, "n_seeds": 100, "speed": [1.3, 2.0]}
    # a folder with results from before settings were recorded is not adopted under today's settings
    old = tmp_path / "old"
    (old / "eval").mkdir(parents=True)
    with pytest.raises(EgoBridgeError, match="holds results without a settings.json"):
        pin_settings(old, {"steps": 4000})
    assert not (old / "settings.json").exists()

    report = tmp_path / "eval" / "cell.json"
    write_json(report, {"mean_reward": 0.5})
    monkeypatch.setattr(Path, "replace", lambda *_: (_ for _ in ()).throw(KeyboardInterrupt))  # killed mid-write
    with pytest.raises(KeyboardInterrupt):
        write_json(report, {"mean_reward": 0.9})
    assert json.loads(report.read_text()) == {"mean_reward": 0.5}  # the old file, whole
    assert [p.name for p in report.parent.iterdir()] == ["cell.json"]  # and no temp file left beside it


def test_the_lerobot_pin_is_the_one_pyproject_installs():
    from packaging.requirements import Requirement

    from lerobot_egobridge.cotrain.lerobot_pin import SUPPORTED_LEROBOT

    pyproject = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
    pins = [r for r in map(Requirement, pyproject["project"]["dependencies"]) if r.name == "lerobot"]
    assert [str(r.specifier) for r in pins] == [f"=={SUPPORTED_LEROBOT}"]
