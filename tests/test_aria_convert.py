"""convert-aria on synthetic sessions with closed-form ground truth (make-sample aria)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lerobot_egobridge.aria import sample as sa
from lerobot_egobridge.aria.session import (
    AriaOptions,
    find_session,
    open_rgb,
    plan_session,
)
from lerobot_egobridge.cli import main

STEP_NS = int(3e9 / sa.FPS)



def expected_chunk(
    spec: sa.AriaSampleSpec, ref_ns: int, end_ns: int, hand: int, t_device_camera: np.ndarray = sa.T_DEVICE_CAMERA
) -> tuple[np.ndarray, np.ndarray]:
    """Plain per-sample reference: (10,3) camera-frame points and (10,) padding for one hand.

    World hand = straight line between the two ground-truth hand samples around the query;
    camera = ground-truth head pose at the RGB frame time composed with T_device_camera.
    """
    hand_ns = sa.hand_times_ns(spec)
    present = sa.left_present(spec, hand_ns) if hand == 0 else np.ones(len(hand_ns), bool)
    cam_from_world = np.linalg.inv(sa.head_pose(np.array([ref_ns * 1e-9]))[0] @ t_device_camera)
    points, pad = np.zeros((10, 3)), np.zeros(10, bool)
    for i in range(10):
        q = ref_ns + i * STEP_NS
        j = int(np.searchsorted(hand_ns, q, side="right")) - 1
        if q > end_ns or not (present[j] and present[j + 1]):
            pad[i] = True
            continue
        w = (q - hand_ns[j]) / (hand_ns[j + 1] - hand_ns[j])
        world = (1 - w) * sa.hand_world(np.array([hand_ns[j] * 1e-9]))[0, hand] + w * sa.hand_world(
            np.array([hand_ns[j + 1] * 1e-9])
        )[0, hand]
        points[i] = (cam_from_world @ np.append(world, 1.0))[:3]
    return points, pad


@pytest.fixture(scope="module")
def converted(tmp_path_factory) -> tuple[Path, sa.AriaSampleSpec]:
    root = tmp_path_factory.mktemp("aria")
    assert main(["make-sample", "aria", "--out", str(root / "samples")]) == 0
    out = root / "dataset"
    code = main(
        [
            "convert-aria",
            "--session",
            str(root / "samples" / "session_000"),
            "--out",
            str(out),
            "--repo-id",
            "local/aria_sample",
            "--hands",
            "both",
        ]
    )
    assert code == 0
    return out, sa.AriaSampleSpec(seed=0)


def test_actions_equal_analytic_projection(converted) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    out, spec = converted
    ds = LeRobotDataset("local/aria_sample", root=out)
    ref = sa.frame_times_ns(spec)
    assert (ds.meta.total_frames, ds.meta.total_episodes, ds.fps) == (len(ref), 1, 30)
    frames = ds.hf_dataset.with_format("numpy")[:]
    action, pad, hand_pad = frames["action"], frames["action_is_pad"], frames["hand_is_pad"]
    assert action.shape == (len(ref), 10, 6) and action.dtype == np.float32
    n_checked = 0
    for k, r in enumerate(ref):
        exp_l, pad_l = expected_chunk(spec, int(r), int(ref[-1]), 0)
        exp_r, pad_r = expected_chunk(spec, int(r), int(ref[-1]), 1)
        np.testing.assert_array_equal(hand_pad[k], np.stack([pad_l, pad_r], 1))
        np.testing.assert_array_equal(pad[k], pad_l | pad_r)
        np.testing.assert_allclose(action[k][~pad_l, :3], exp_l[~pad_l], atol=1e-5, rtol=0)
        np.testing.assert_allclose(action[k][~pad_r, 3:], exp_r[~pad_r], atol=1e-5, rtol=0)
        assert (action[k][pad_l, :3] == 0).all() and (action[k][pad_r, 3:] == 0).all()
        np.testing.assert_array_equal(frames["observation.state"][k], action[k][0])
        n_checked += int((~pad_l).sum() + (~pad_r).sum())
    assert n_checked > 1200  # most samples are real, not padding
    # The left-hand dropout (confidence -1 rows) and the episode end both produce padding.
    assert hand_pad[:, 0, 0].sum() > 5 and pad[-1, 1:].all() and not pad[0].any()


def test_image_stream_and_record(converted) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    out, spec = converted
    ds = LeRobotDataset("local/aria_sample", root=out)
    assert ds.meta.features["observation.images.ego"]["shape"] == (480, 640, 3)
    image = ds[45]["observation.images.ego"].numpy()  # (3, H, W) in [0, 1]
    # The right hand (green disc) is drawn where its state projects with the linear intrinsics.
    x, y, z = ds[45]["observation.state"].numpy()[3:]
    u, v = sa.FOCAL_PX * x / z + 319.5, sa.FOCAL_PX * y / z + 239.5
    pixel = image[:, int(round(v)), int(round(u))]
    assert pixel[1] > 0.7 and pixel[0] < 0.4, pixel
    record = json.loads((out / "meta" / "egobridge_conversion.json").read_text())
    assert record["total_frames"] == len(sa.frame_times_ns(spec))
    np.testing.assert_allclose(record["sessions"][0]["T_device_camera"], sa.T_DEVICE_CAMERA, atol=1e-8)


def _plan(session_dir: Path, hands: str):
    session = find_session(session_dir)
    opts = AriaOptions(hands=hands)
    source = open_rgb(session.rgb, opts.image_hw, None)
    try:
        return plan_session(session, opts, source)
    finally:
        source.close()


def test_single_hand_selects_columns_and_pose_hole_splits(tmp_path) -> None:
    spec = sa.AriaSampleSpec(n_frames=60, pose_hole_s=(1.0, 1.2))
    session_dir = sa.write_aria_sample(tmp_path / "s", spec)
    both, right = _plan(session_dir, "both"), _plan(session_dir, "right")
    # Frames whose own time lies in the pose hole are dropped and split the episode.
    ref = sa.frame_times_ns(spec)
    in_hole = (ref * 1e-9 - spec.start_s >= 1.0 - 0.02) & (ref * 1e-9 - spec.start_s <= 1.2 + 0.02)
    assert len(both.frames) == 2 and both.dropped_ticks >= int(in_hole.sum()) - 1
    kept = np.concatenate(both.frame_index)
    assert not np.isin(kept, np.flatnonzero(in_hole)).any()
    for b, r in zip(both.frames, right.frames, strict=True):
        np.testing.assert_array_equal(b.action[..., 3:], r.action)
        np.testing.assert_array_equal(b.hand_is_pad[..., 1], r.hand_is_pad[..., 0])
    # Hand samples taken inside the hole cannot be lifted to world: padded, never invented.
    first = both.frames[0]
    last_ref = ref[both.frame_index[0][-1]]
    exp_l, pad_l = expected_chunk(spec, int(ref[both.frame_index[0][0]]), int(last_ref), 0)
    assert first.hand_is_pad[0, :, 0].tolist() == pad_l.tolist()


def test_two_sessions_in_parallel_processes(tmp_path) -> None:
    """Two sessions, two worker processes: one dataset, episodes in input order, exact labels."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    specs = [sa.AriaSampleSpec(n_frames=30, seed=1), sa.AriaSampleSpec(n_frames=24, seed=2, start_s=10.5)]
    args = []
    for i, spec in enumerate(specs):
        sa.write_aria_sample(tmp_path / f"s{i}", spec)
        args += ["--session", str(tmp_path / f"s{i}")]
    out = tmp_path / "ds"
    assert (
        main(["convert-aria", *args, "--out", str(out), "--repo-id", "local/two", "--hands", "left", "--workers", "2"])
        == 0
    )
    ds = LeRobotDataset("local/two", root=out)
    assert (ds.meta.total_episodes, ds.meta.total_frames) == (2, 54)
    frames = ds.hf_dataset.with_format("numpy")[:]
    offset = 0
    for ep, spec in enumerate(specs):
        ref = sa.frame_times_ns(spec)
        for k, r in enumerate(ref):
            exp, pad = expected_chunk(spec, int(r), int(ref[-1]), 0)
            np.testing.assert_array_equal(frames["action_is_pad"][offset + k], pad)
            np.testing.assert_allclose(frames["action"][offset + k][~pad], exp[~pad], atol=1e-5, rtol=0)
        assert (frames["episode_index"][offset : offset + len(ref)] == ep).all()
        offset += len(ref)
    assert [ds.meta.tasks.index[i] for i in (0, 1)] == ["s0", "s1"]
    # The image survived the lossless part + single encode: the left disc is red where projected.
    k = 5
    x, y, z = frames["observation.state"][k]
    pixel = ds[k]["observation.images.ego"].numpy()[
        :, int(round(sa.FOCAL_PX * y / z + 239.5)), int(round(sa.FOCAL_PX * x / z + 319.5))
    ]
    assert pixel[0] > 0.7 and pixel[1] < 0.4, pixel
