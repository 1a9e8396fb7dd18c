"""The egobridge policy on hand-made batches: config inference, losses, routing, save/load."""

from __future__ import annotations

import math

import pytest
import torch
import torch.nn.functional as F
from lerobot.configs.types import FeatureType, PolicyFeature

from lerobot_egobridge.policy.bc_loss import human_bc_loss, robot_bc_loss
from lerobot_egobridge.policy.configuration_egobridge import EgoBridgeConfig, human_key
from lerobot_egobridge.policy.modeling_egobridge import EgoBridgePolicy

TINY = dict(
    chunk_size=6, n_action_steps=4, d_model=16, d_proj=16, stem_heads=2, attn_head_dim=8, n_stem_queries=2,
    n_context_tokens=2, trunk_heads=2, trunk_layers=1, head_heads=2, head_layers=1, head_dim=8, dropout=0.0,
    device="cpu", push_to_hub=False,
)
IMG = (3, 32, 32)


def make_config(robot_action: int = 14, human_action: int | None = 6, **overrides) -> EgoBridgeConfig:
    cfg = EgoBridgeConfig(**{**TINY, **overrides})
    cfg.input_features = {
        "observation.images.ego": PolicyFeature(FeatureType.VISUAL, IMG),
        "observation.images.wrist_left": PolicyFeature(FeatureType.VISUAL, IMG),
        "observation.state": PolicyFeature(FeatureType.STATE, (14,)),
    }
    cfg.output_features = {"action": PolicyFeature(FeatureType.ACTION, (robot_action,))}
    if human_action is not None:
        cfg.human_features = {
            human_key("observation.images.ego"): PolicyFeature(FeatureType.VISUAL, IMG),
            human_key("observation.state"): PolicyFeature(FeatureType.STATE, (human_action,)),
            human_key("action"): PolicyFeature(FeatureType.ACTION, (human_action,)),
        }
    return cfg


def make_batch(cfg: EgoBridgeConfig, b: int = 4, human: bool = True, seed: int = 0) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    k, d_a = cfg.chunk_size, cfg.action_dim
    batch = {
        "observation.images.ego": torch.rand(b, *IMG, generator=g),
        "observation.images.wrist_left": torch.rand(b, *IMG, generator=g),
        "observation.state": torch.randn(b, 14, generator=g),
        "action": torch.randn(b, k, d_a, generator=g),
        "action_is_pad": torch.zeros(b, k, dtype=torch.bool),
    }
    if human:
        d_h = cfg.human_features[human_key("action")].shape[0]
        batch |= {
            human_key("observation.images.ego"): torch.rand(b, *IMG, generator=g),
            human_key("observation.state"): torch.randn(b, d_h, generator=g),
            human_key("action"): torch.randn(b, k, d_h, generator=g),
            human_key("action_is_pad"): torch.zeros(b, k, dtype=torch.bool),
        }
    return batch


@pytest.mark.parametrize(
    ("d_h", "d_r", "expected"),
    [(3, 7, [0, 1, 2]), (6, 14, [0, 1, 2, 7, 8, 9]), (2, 2, [0, 1]), (14, 14, list(range(14)))],
)
def test_human_action_dims_inferred_for_common_layouts(d_h, d_r, expected):
    assert make_config(robot_action=d_r, human_action=d_h).resolved_human_action_dims() == expected


def test_human_action_dims_unplaceable_layout_fails_with_message():
    with pytest.raises(ValueError, match="cannot place a 4-d human action onto the 14-d robot action"):
        make_config(human_action=4).resolved_human_action_dims()
    assert make_config(human_action=4, human_action_dims=[0, 1, 2, 7]).resolved_human_action_dims() == [0, 1, 2, 7]


def test_config_rejects_unknown_switches():
    with pytest.raises(ValueError, match="alignment='wasserstein'"):
        EgoBridgeConfig(alignment="wasserstein")
    with pytest.raises(ValueError, match="dtw_discount"):
        EgoBridgeConfig(dtw_discount=0.0)


def test_robot_loss_matches_the_paper_formula_per_arm():
    g = torch.Generator().manual_seed(0)
    pred, target = torch.randn(3, 5, 14, generator=g), torch.randn(3, 5, 14, generator=g)
    pad = torch.zeros(3, 5, dtype=torch.bool)
    pad[0, 3:] = True
    valid = ~pad
    expected = 0.0
    p, t = pred[valid].view(-1, 2, 7), target[valid].view(-1, 2, 7)
    expected = (
        F.smooth_l1_loss(p[..., :3], t[..., :3])
        + F.smooth_l1_loss(p[..., 6], t[..., 6])
        + 0.5 * F.mse_loss(p[..., 3:6], t[..., 3:6])
    )
    torch.testing.assert_close(robot_bc_loss(pred, target, pad, "arms"), expected)
    torch.testing.assert_close(robot_bc_loss(pred, target, pad, "plain"), F.smooth_l1_loss(pred[valid], target[valid]))


def test_human_loss_ignores_padded_steps():
    pred, target = torch.zeros(2, 4, 3), torch.ones(2, 4, 3)
    pad = torch.zeros(2, 4, dtype=torch.bool)
    target[1, 2:] = 100.0
    pad[1, 2:] = True
    torch.testing.assert_close(human_bc_loss(pred, target, pad), torch.tensor(0.5))


@pytest.mark.parametrize("alignment", ["joint_ot", "ot", "mmd", "none"])
def test_forward_routes_both_embodiments_and_logs_diagnostics(alignment):
    torch.manual_seed(0)
    cfg = make_config(alignment=alignment)
    policy = EgoBridgePolicy(cfg)
    loss, log = policy.forward(make_batch(cfg))
    assert loss.ndim == 0 and torch.isfinite(loss)
    assert {"robot_bc", "human_bc", "latent_w2"} <= set(log)
    if alignment == "none":
        assert "align_loss" not in log
        torch.testing.assert_close(loss.item(), log["robot_bc"] + log["human_bc"], rtol=1e-5, atol=1e-6)
    else:
        # MMD has its own weight (the paper's lambda_MMD = 1.0); the OT losses use alpha.
        weight = cfg.mmd_weight if alignment == "mmd" else cfg.alpha
        assert weight == (1.0 if alignment == "mmd" else cfg.alpha) and cfg.alpha != 1.0
        torch.testing.assert_close(
            loss.item(), log["robot_bc"] + log["human_bc"] + weight * log["align_loss"], rtol=1e-5, atol=1e-5
        )
    assert ("pair_agreement" in log) == (alignment == "joint_ot")
    assert "latent_w2_scale_free" in log


def test_human_data_changes_the_loss_and_target_only_batches_still_train():
    torch.manual_seed(0)
    cfg = make_config()
    policy = EgoBridgePolicy(cfg)
    with_human, _ = policy.forward(make_batch(cfg))
    robot_only, log = policy.forward(make_batch(cfg, human=False))
    assert set(log) == {"robot_bc"}
    assert with_human.item() > robot_only.item()


def test_alignment_gradient_reaches_the_shared_encoder_but_not_the_head():
    torch.manual_seed(0)
    cfg = make_config()
    policy = EgoBridgePolicy(cfg)
    batch = make_batch(cfg)
    z_h, z_r = policy.encode_human(batch), policy.encode_robot(batch)
    align = policy.alignment(z_h, z_r, batch[human_key("action")], batch["action"][..., policy.human_dims])
    align.loss.backward()
    ego_grad = policy.model.ego_stem.proj.weight.grad
    assert ego_grad is not None and ego_grad.abs().sum() > 0
    assert all(p.grad is None or p.grad.abs().sum() == 0 for p in policy.model.head.parameters())


def test_select_action_pops_a_queue_of_n_action_steps_from_one_chunk():
    torch.manual_seed(0)
    cfg = make_config()
    policy = EgoBridgePolicy(cfg).eval()
    obs = {k: v for k, v in make_batch(cfg, b=2, human=False).items() if k.startswith("observation")}
    chunk = policy.predict_action_chunk(obs)
    assert chunk.shape == (2, cfg.chunk_size, 14)
    actions = [policy.select_action(obs) for _ in range(cfg.n_action_steps)]
    torch.testing.assert_close(torch.stack(actions, 1), chunk[:, : cfg.n_action_steps])
    policy.select_action(obs)  # queue empty -> a fresh chunk
    assert len(policy._action_queue) == cfg.n_action_steps - 1
    policy.reset()
    assert len(policy._action_queue) == 0


def ensembled_by_hand(chunks: list[torch.Tensor], coeff: float) -> list[torch.Tensor]:
    """ACT's rule written out: at step t, every chunk predicted at j <= t that reaches t (t - j < k)
    votes chunk_j[t - j], the oldest with weight 1 and each newer exp(-coeff) times the one before."""
    out = []
    for t in range(len(chunks)):
        votes = [chunks[j][:, t - j] for j in range(t + 1) if t - j < chunks[j].shape[1]]
        w = [math.exp(-coeff * i) for i in range(len(votes))]
        out.append(sum(wi * v for wi, v in zip(w, votes, strict=True)) / sum(w))
    return out


@pytest.mark.parametrize("coeff", [0.0, 0.5])
def test_policy_acts_with_the_temporal_ensemble_after_reload_and_checks_its_settings(tmp_path, coeff):
    torch.manual_seed(0)
    cfg = make_config(n_action_steps=1, temporal_ensemble_coeff=coeff)
    policy = EgoBridgePolicy(cfg).eval()
    policy.save_pretrained(tmp_path)
    loaded = EgoBridgePolicy.from_pretrained(tmp_path).eval()
    assert loaded.config.temporal_ensemble_coeff == coeff
    observations = [
        {k: v for k, v in make_batch(cfg, b=2, human=False, seed=s).items() if k.startswith("observation")}
        for s in range(8)  # more steps than the chunk (6): old chunks drop out
    ]
    chunks = [policy.predict_action_chunk(o) for o in observations]
    loaded.reset()
    actions = [loaded.select_action(o) for o in observations]
    for a, b in zip(actions, ensembled_by_hand(chunks, coeff), strict=True):
        torch.testing.assert_close(a, b)
    loaded.reset()  # a new episode starts from nothing
    torch.testing.assert_close(loaded.select_action(observations[5]), chunks[5][:, 0])
    with pytest.raises(ValueError, match="n_action_steps=1"):
        make_config(n_action_steps=4, temporal_ensemble_coeff=coeff)


def test_save_and_reload_round_trip_keeps_human_stems_and_outputs(tmp_path):
    torch.manual_seed(0)
    cfg = make_config()
    policy = EgoBridgePolicy(cfg).eval()
    batch = make_batch(cfg)
    policy.save_pretrained(tmp_path)
    loaded = EgoBridgePolicy.from_pretrained(tmp_path).eval()
    assert loaded.config.human_features == cfg.human_features
    torch.testing.assert_close(loaded.predict_action_chunk(batch), policy.predict_action_chunk(batch))
    torch.testing.assert_close(loaded.encode_human(batch), policy.encode_human(batch))


def test_small_conv_trunk_serves_the_transformer_stems_and_round_trips(tmp_path):
    """image_encoder=small_conv is one mechanism for both backbones: every vision stem of the
    transformer gets the CPU trunk (stride 8, its own channels), trains both embodiments, reloads."""
    from lerobot_egobridge.policy.small_conv import SmallConvTrunk

    torch.manual_seed(0)
    cfg = make_config(image_encoder="small_conv")
    policy = EgoBridgePolicy(cfg)
    stems = [policy.model.ego_stem, *policy.model.wrist_stems]
    assert len(stems) == 2 and all(isinstance(s.backbone, SmallConvTrunk) for s in stems)
    assert stems[0].backbone(torch.rand(1, *IMG)).shape == (1, 64, 4, 4)  # 32x32 -> 4x4 patches
    batch = make_batch(cfg)
    loss, log = policy.forward(batch)
    loss.backward()
    assert torch.isfinite(loss) and {"robot_bc", "human_bc", "align_loss"} <= set(log)
    assert all(p.grad is not None for p in policy.model.ego_stem.backbone.parameters())
    policy.eval().save_pretrained(tmp_path)
    loaded = EgoBridgePolicy.from_pretrained(tmp_path).eval()
    assert isinstance(loaded.model.ego_stem.backbone, SmallConvTrunk)
    torch.testing.assert_close(loaded.predict_action_chunk(batch), policy.predict_action_chunk(batch))


def test_random_shift_crops_each_training_frame_from_its_padded_self_and_leaves_acting_alone():
    """Every shifted frame equals the replicate-padded frame cropped at one offset within +-pixels (found by
    search, not by replaying the random draw); offsets differ across the batch; eval mode is the identity."""
    from lerobot_egobridge.policy.random_shift import RandomShift

    torch.manual_seed(0)
    p, images = 3, torch.rand(64, 3, 12, 10)
    shift = RandomShift(p).train()
    out = shift(images)
    offsets = []
    for image, shifted in zip(images, out, strict=True):
        padded = F.pad(image[None], (p, p, p, p), mode="replicate")[0]
        found = [(dy, dx) for dy in range(2 * p + 1) for dx in range(2 * p + 1)
                 if torch.equal(padded[:, dy : dy + 12, dx : dx + 10], shifted)]  # fmt: skip
        assert found, "a shifted frame is not a crop of its padded frame"
        offsets.append(found[0])
    dys, dxs = {dy for dy, _ in offsets}, {dx for _, dx in offsets}
    assert {0, 2 * p} <= dys and {0, 2 * p} <= dxs  # the whole +-p range, in both axes
    assert any(dy != dx for dy, dx in offsets)  # drawn independently
    assert torch.equal(shift.eval()(images), images)
    assert torch.equal(RandomShift(0).train()(images), images)


def test_image_shift_reaches_every_vision_stem_while_training_only(tmp_path):
    with pytest.raises(ValueError, match="image_shift"):
        make_config(image_shift=-1)
    with pytest.raises(ValueError, match="image_shift"):
        make_config(backbone="diffusion", image_shift=2)
    torch.manual_seed(0)
    cfg = make_config(image_encoder="small_conv", image_shift=4)
    policy = EgoBridgePolicy(cfg)
    stems = [policy.model.ego_stem, *policy.model.wrist_stems]
    assert all(s.shift.pixels == 4 for s in stems)
    batch = make_batch(cfg)
    policy.train()
    first, _ = policy.forward(batch)
    second, _ = policy.forward(batch)
    assert not torch.equal(first, second)  # new offsets on every step
    policy.eval().save_pretrained(tmp_path)
    loaded = EgoBridgePolicy.from_pretrained(tmp_path).eval()
    assert loaded.config.image_shift == 4
    torch.testing.assert_close(loaded.predict_action_chunk(batch), policy.predict_action_chunk(batch))


def test_a_state_dimension_the_demos_hold_still_is_frozen_a_small_one_floored_and_both_are_saved(tmp_path):
    from lerobot.policies.factory import make_pre_post_processors

    from lerobot_egobridge.policy.processor_egobridge import condition_state_stats, make_egobridge_pre_post_processors

    cfg = make_config()  # state_std_floor 0.1, state_freeze_ratio 0.01
    std = torch.full((14,), 0.5)
    std[3] = 1e-4  # a wrist joint a scripted expert holds within 1e-3 rad: under 0.01 x 0.5, frozen
    std[5] = 0.02  # one it barely moves: over 0.005, under 0.05, floored to 0.05
    human_std = torch.tensor([0.1, 0.2, 1e-4, 0.1, 0.01, 0.4])  # on its own feature's largest, 0.4
    stats = {
        "observation.state": {"mean": torch.zeros(14), "std": std},
        "action": {"mean": torch.zeros(14), "std": torch.full((14,), 1e-4)},
        human_key("observation.state"): {"mean": torch.zeros(6), "std": human_std},
        human_key("action"): {"mean": torch.zeros(6), "std": torch.ones(6)},
    }
    pre, post = make_egobridge_pre_post_processors(cfg, dataset_stats=stats)
    state = torch.full((1, 14), 0.2)
    human_state = torch.full((1, 6), 0.2)
    out = pre({"observation.state": state, human_key("observation.state"): human_state})
    expected = state / std.clamp(min=0.05)
    expected[0, 3] = 0.0
    torch.testing.assert_close(out["observation.state"], expected, rtol=1e-4, atol=1e-4)
    assert float(out["observation.state"][0, 3]) == 0.0  # not 2000, whatever the robot does with it
    assert float(out["observation.state"][0, 5]) == pytest.approx(4.0, rel=1e-3)  # not 10
    human_expected = human_state / human_std.clamp(min=0.04)
    human_expected[0, 2] = 0.0
    torch.testing.assert_close(out[human_key("observation.state")], human_expected, rtol=1e-4, atol=1e-4)
    action = torch.full((1, 6, 14), 2e-4)  # actions keep their own stats: they are outputs, never fed back
    torch.testing.assert_close(pre({"observation.state": state, "action": action})["action"], action / 1e-4, rtol=1e-3, atol=1e-3)

    features = {"observation.state": cfg.input_features["observation.state"]}
    once = condition_state_stats(stats, features, 0.1, 0.01)
    twice = condition_state_stats(once, features, 0.1, 0.01)
    torch.testing.assert_close(twice["observation.state"]["std"], once["observation.state"]["std"])

    pre.save_pretrained(tmp_path)
    post.save_pretrained(tmp_path)  # a checkpoint carries the conditioned stats: lerobot-eval needs nothing else
    from safetensors.torch import load_file

    saved = {path.name: load_file(path) for path in tmp_path.glob("*.safetensors")}
    frozen = {name: {key for key, value in tensors.items() if not torch.isfinite(value).all()} for name, tensors in saved.items()}
    # only the normaliser of the inputs holds frozen (inf) stds; the unnormaliser of the actions keeps plain stats
    assert sorted(k for k, v in frozen.items() if v) == ["policy_preprocessor_step_3_normalizer_processor.safetensors"], frozen
    assert frozen["policy_preprocessor_step_3_normalizer_processor.safetensors"] == {
        "observation.state.std", f"{human_key('observation.state')}.std"}, frozen
    assert any(name.startswith("policy_postprocessor") for name in saved), frozen
    reloaded, _ = make_pre_post_processors(cfg, pretrained_path=str(tmp_path))
    torch.testing.assert_close(reloaded({"observation.state": state})["observation.state"], expected, rtol=1e-4, atol=1e-4)

    floor_only, _ = make_egobridge_pre_post_processors(make_config(state_freeze_ratio=0.0), dataset_stats=stats)
    assert float(floor_only({"observation.state": state})["observation.state"][0, 3]) == pytest.approx(4.0, rel=1e-3)
    plain, _ = make_egobridge_pre_post_processors(make_config(state_std_floor=0.0, state_freeze_ratio=0.0), dataset_stats=stats)
    assert float(plain({"observation.state": state})["observation.state"][0, 3]) == pytest.approx(2000, rel=1e-3)
    for name in ("state_std_floor", "state_freeze_ratio"):
        with pytest.raises(ValueError, match=name):
            make_config(**{name: 2.0})


@pytest.mark.parametrize("mode, lo_key, hi_key", [("MIN_MAX", "min", "max"), ("QUANTILES", "q01", "q99"),
                                                   ("QUANTILE10", "q10", "q90")])  # fmt: skip
def test_the_interval_modes_freeze_and_floor_state_dimensions_as_mean_std_does(tmp_path, mode, lo_key, hi_key):
    from lerobot.configs.types import NormalizationMode
    from lerobot.policies.factory import make_pre_post_processors

    from lerobot_egobridge.policy.processor_egobridge import condition_state_stats, make_egobridge_pre_post_processors

    mapping = {"VISUAL": NormalizationMode.MEAN_STD, "STATE": NormalizationMode(mode),
               "ACTION": NormalizationMode.MEAN_STD}  # fmt: skip
    cfg = make_config(human_action=None, normalization_mapping=mapping)  # floor 0.1, freeze 0.01
    lo, hi = torch.full((14,), -1.0), torch.full((14,), 1.0)  # half width 1 everywhere...
    lo[3], hi[3] = 0.3, 0.3 + 2e-4  # ...but a joint held still (half width 1e-4): frozen
    lo[5], hi[5] = 0.5, 0.54  # one barely moved (half width 0.02): widened to 0.1 about its midpoint, 0.52
    lo[7], hi[7] = 0.1, 2.1  # an ordinary one whose midpoint -/+ half width is not lo in float32
    stats = {"observation.state": {lo_key: lo, hi_key: hi, "mean": torch.zeros(14), "std": torch.ones(14)},
             "action": {"mean": torch.zeros(14), "std": torch.ones(14)}}  # fmt: skip
    pre, post = make_egobridge_pre_post_processors(cfg, dataset_stats=stats)
    state = torch.full((1, 14), 0.5)  # 0.2 rad off the frozen joint's value: 2000 half widths away
    out = pre({"observation.state": state})["observation.state"]
    expected = torch.full((1, 14), 0.5)  # 2 (x - lo) / (hi - lo) - 1 on [-1, 1]
    expected[0, 3] = 0.0
    expected[0, 5] = (0.5 - 0.52) / 0.1
    expected[0, 7] = 2 * (0.5 - 0.1) / 2.0 - 1
    torch.testing.assert_close(out, expected, rtol=1e-5, atol=1e-5)
    assert float(out[0, 3]) == 0.0  # exactly: LeRobot's normaliser sees x - lo == (hi - lo) / 2
    plain, _ = make_egobridge_pre_post_processors(make_config(human_action=None, normalization_mapping=mapping,
                                                              state_std_floor=0.0, state_freeze_ratio=0.0),
                                                  dataset_stats=stats)  # fmt: skip
    assert float(plain({"observation.state": state})["observation.state"][0, 3]) == pytest.approx(1999, rel=1e-2)

    features = {"observation.state": cfg.input_features["observation.state"]}
    once = condition_state_stats(stats, features, 0.1, 0.01)
    twice = condition_state_stats(once, features, 0.1, 0.01)
    for key in (lo_key, hi_key, "std"):
        torch.testing.assert_close(twice["observation.state"][key], once["observation.state"][key], rtol=0, atol=0)
    untouched = [i for i in range(14) if i not in (3, 5)]  # neither frozen nor widened: bounds bit for bit (7!)
    assert torch.equal(once["observation.state"][lo_key][untouched], lo[untouched])
    assert torch.equal(once["observation.state"][hi_key][untouched], hi[untouched])
    pre.save_pretrained(tmp_path)  # the checkpoint's normaliser keeps the conditioned interval
    post.save_pretrained(tmp_path)
    reloaded, _ = make_pre_post_processors(cfg, pretrained_path=str(tmp_path))
    torch.testing.assert_close(reloaded({"observation.state": state})["observation.state"], expected, rtol=1e-5, atol=1e-5)


def make_pusht_like_config(**overrides) -> EgoBridgeConfig:
    cfg = EgoBridgeConfig(**{
        **TINY, "backbone": "diffusion", "chunk_size": 8, "n_action_steps": 4, "down_dims": (16, 32),
        "diffusion_step_embed_dim": 16, "spatial_softmax_num_keypoints": 8, "n_groups": 4, "num_train_timesteps": 10,
        **overrides,
    })
    cfg.input_features = {
        "observation.image": PolicyFeature(FeatureType.VISUAL, IMG),
        "observation.state": PolicyFeature(FeatureType.STATE, (2,)),
    }
    cfg.output_features = {"action": PolicyFeature(FeatureType.ACTION, (2,))}
    cfg.human_features = {
        human_key("observation.image"): PolicyFeature(FeatureType.VISUAL, IMG),
        human_key("observation.state"): PolicyFeature(FeatureType.STATE, (2,)),
        human_key("action"): PolicyFeature(FeatureType.ACTION, (2,)),
    }
    return cfg


def pusht_like_batch(b: int = 4, k: int = 8, seed: int = 0) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    batch = {}
    for prefix in ("observation.", human_key("")):
        batch[prefix + "image"] = torch.rand(b, *IMG, generator=g)
        batch[prefix + "state"] = torch.randn(b, 2, generator=g)
    batch["action"] = torch.randn(b, k, 2, generator=g)
    batch[human_key("action")] = torch.randn(b, k, 2, generator=g)
    return batch


def test_diffusion_backbone_loss_is_lerobots_diffusion_loss_and_z_is_its_conditioning():
    torch.manual_seed(0)
    policy = EgoBridgePolicy(make_pusht_like_config())
    batch = pusht_like_batch()
    net = policy.model.net
    stacked = {"observation.state": batch["observation.state"].unsqueeze(1),
               "observation.images": batch["observation.image"][:, None, None], "action": batch["action"],
               "action_is_pad": torch.zeros(4, 8, dtype=torch.bool)}
    z = policy.encode_robot(batch)
    torch.testing.assert_close(z, net._prepare_global_conditioning(stacked))
    assert z.shape == (4, 2 * 8 + 2)  # spatial-softmax keypoints (x, y) || agent state
    torch.manual_seed(7)
    ours = policy.model.robot_bc(z, batch)
    torch.manual_seed(7)
    torch.testing.assert_close(ours, net.compute_loss(stacked))


def test_diffusion_backbone_cotrains_and_acts():
    torch.manual_seed(0)
    cfg = make_pusht_like_config()
    policy = EgoBridgePolicy(cfg)
    loss, log = policy.forward(pusht_like_batch())
    assert torch.isfinite(loss) and {"robot_bc", "human_bc", "align_loss", "latent_w2", "pair_agreement"} <= set(log)
    policy.eval()
    obs = {k: v[:2] for k, v in pusht_like_batch().items() if k in ("observation.image", "observation.state")}
    assert policy.predict_action_chunk(obs).shape == (2, 8, 2)
    assert policy.select_action(obs).shape == (2, 2) and len(policy._action_queue) == cfg.n_action_steps - 1


def test_diffusion_backbone_refuses_a_human_it_cannot_share_the_encoder_with():
    cfg = make_pusht_like_config()
    cfg.human_features[human_key("observation.state")] = PolicyFeature(FeatureType.STATE, (3,))
    with pytest.raises(ValueError, match="human 'observation.state' must match"):
        cfg.validate_features()


def test_ema_follows_the_warmup_schedule_and_is_what_acts(tmp_path):
    torch.manual_seed(0)
    cfg = make_config(ema_power=0.75)
    policy = EgoBridgePolicy(cfg)
    w = policy.model.head.out.weight
    ema_w = policy.ema.average.head.out.weight
    start = ema_w.clone()
    assert policy.ema.decay() == 0.0
    with torch.no_grad():
        w.add_(1.0)
    policy.update()  # decay 0: the average jumps to the weights
    torch.testing.assert_close(ema_w, w)
    with torch.no_grad():
        w.add_(1.0)
    d = 1 - 2 ** -0.75
    policy.update()
    torch.testing.assert_close(ema_w, d * (start + 1) + (1 - d) * w)
    assert all(p is not ema_w for p in policy.get_optim_params())
    obs = {k: v for k, v in make_batch(cfg, b=2, human=False).items() if k.startswith("observation")}
    policy.eval()
    chunk = policy.predict_action_chunk(obs)
    torch.testing.assert_close(chunk, policy.ema.average.act(policy.ema.average.encode_robot(obs)))
    policy.save_pretrained(tmp_path)
    loaded = EgoBridgePolicy.from_pretrained(tmp_path)
    torch.testing.assert_close(loaded.ema.average.head.out.weight, ema_w)
    assert int(loaded.ema.step) == 2
