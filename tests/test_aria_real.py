"""The real Aria sample files (../shared/data/aria_samples): our MPS readers agree with
projectaria_tools' own, and the real VRS decodes and undistorts with the right geometry."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lerobot_egobridge.aria.mps import (
    read_closed_loop_trajectory,
    read_hand_tracking_results,
    read_wrist_and_palm_poses,
)

SAMPLES = Path(__file__).resolve().parents[2] / "shared" / "data" / "aria_samples"
if not SAMPLES.is_dir():
    pytest.skip(f"real Aria samples not found at {SAMPLES}", allow_module_level=True)
HANDS = SAMPLES / "mps" / "hand_tracking"


def test_closed_loop_trajectory_matches_projectaria_tools() -> None:
    mps = pytest.importorskip("projectaria_tools.core.mps")
    ours = read_closed_loop_trajectory(SAMPLES / "mps" / "slam" / "closed_loop_trajectory.csv")
    theirs = mps.read_closed_loop_trajectory(str(SAMPLES / "mps" / "slam" / "closed_loop_trajectory.csv"))
    assert len(ours.times_ns) == len(theirs) == 11517
    idx = np.linspace(0, len(theirs) - 1, 50).astype(int)
    their_t = np.array([theirs[i].tracking_timestamp.total_seconds() * 1e9 for i in idx])
    np.testing.assert_allclose(ours.times_ns[idx], their_t, atol=1.0)
    pose, ok, _ = ours.lookup(ours.times_ns[idx], 0)
    assert ok.all()
    np.testing.assert_allclose(pose, [theirs[i].transform_world_device.to_matrix() for i in idx], atol=1e-6)


@pytest.mark.parametrize("name", ["hand_tracking_results_v1.csv", "hand_tracking_results_v2.csv"])
def test_hand_tracking_results_match_projectaria_tools(name: str) -> None:
    ht = pytest.importorskip("projectaria_tools.core.mps").hand_tracking
    ours = read_hand_tracking_results(HANDS / name)
    theirs = ht.read_hand_tracking_results(str(HANDS / name))
    assert len(theirs) == len(ours.times_ns) == 8
    for n, result in enumerate(theirs):
        assert ours.times_ns[n] == result.tracking_timestamp.total_seconds() * 1e9 // 1000 * 1000
        for h, side in enumerate((result.left_hand, result.right_hand)):
            assert ours.present[n, h] == (side is not None)  # confidence -1 rows are missing hands
            if side is not None:
                np.testing.assert_allclose(ours.points_device[n, h], side.get_palm_position_device(), atol=1e-9)
    assert (~ours.present).sum() == 10


@pytest.mark.parametrize("name", ["wrist_and_palm_poses.csv", "wrist_and_palm_poses_v2.csv"])
def test_wrist_and_palm_poses_match_projectaria_tools(name: str) -> None:
    ht = pytest.importorskip("projectaria_tools.core.mps").hand_tracking
    ours = read_wrist_and_palm_poses(HANDS / name)
    with pytest.warns(UserWarning):
        theirs = ht.read_wrist_and_palm_poses(str(HANDS / name))
    assert len(theirs) == len(ours.times_ns) == 122
    assert ours.present[:, 0].sum() == 0 and ours.present[:, 1].sum() == 6
    for n, result in enumerate(theirs):
        if result.right_hand is not None:
            assert ours.present[n, 1]
            np.testing.assert_allclose(ours.points_device[n, 1], result.right_hand.palm_position_device, atol=1e-9)


@pytest.fixture(scope="module")
def vrs_source():
    pytest.importorskip("projectaria_tools")
    from lerobot_egobridge.aria.vrs import VrsRgbSource

    return VrsRgbSource(SAMPLES / "recording.vrs", (480, 640))


def test_real_vrs_decodes_and_undistorts_like_projectaria_tools(vrs_source) -> None:
    from projectaria_tools.core import calibration

    assert len(vrs_source.timestamps_ns) == 8 and vrs_source.nominal_rate_hz == 20.0
    src = vrs_source.raw_calib
    linear = calibration.get_linear_camera_calibration(
        480, 640, 266.50860444, "camera-rgb", src.get_transform_device_camera()
    )
    upright = calibration.rotate_camera_calib_cw90deg(linear)
    np.testing.assert_allclose(vrs_source.T_device_camera, upright.get_transform_device_camera().to_matrix(), atol=1e-9)
    for i in (0, 7):
        ours = vrs_source.read(i)
        assert ours.shape == (480, 640, 3) and ours.dtype == np.uint8
        assert ours[160:320, 200:440].std() > 5  # real content in the centre
        raw = vrs_source.read_raw(i)
        theirs = np.rot90(calibration.distort_by_calibration(raw, linear, src), k=3)
        diff = np.abs(ours.astype(int) - theirs.astype(int))
        assert diff.mean() < 1.0 and np.percentile(diff, 99) <= 8, (diff.mean(), np.percentile(diff, 99))


@pytest.mark.parametrize("point_up", [(0.05, -0.08, 0.5), (-0.15, 0.1, 0.6), (0.0, 0.0, 1.0)])
def test_undistortion_puts_a_3d_point_at_its_pinhole_pixel(vrs_source, point_up) -> None:
    """Paint a dot where the fisheye model sees a 3-D point; after undistort + rotation it
    must sit where the 480x640 pinhole (f=266.5, c=(319.5, 239.5)) projects that point."""
    x, y, z = point_up
    raw_pixel = vrs_source.raw_calib.project(np.array([y, -x, z]))  # upright -> raw camera
    raw = np.zeros((1408, 1408, 3), np.uint8)
    u, v = np.round(raw_pixel).astype(int)
    raw[v - 6 : v + 7, u - 6 : u + 7] = 255
    out = vrs_source.undistort(raw)[..., 0].astype(float)
    rows, cols = np.nonzero(out > 128)
    f = 266.50860444
    np.testing.assert_allclose([cols.mean(), rows.mean()], [f * x / z + 319.5, f * y / z + 239.5], atol=1.0)


@pytest.mark.parametrize(
    ("name", "reader"),
    [
        ("hand_tracking_results_v1.csv", read_hand_tracking_results),
        ("hand_tracking_results_v2.csv", read_hand_tracking_results),
        ("wrist_and_palm_poses.csv", read_wrist_and_palm_poses),
        ("wrist_and_palm_poses_v2.csv", read_wrist_and_palm_poses),
    ],
)
def test_real_hand_files_parse_without_projectaria_tools(name: str, reader) -> None:
    """Against the raw CSV read with the csv module: presence = confidence > 0, palm columns."""
    import csv

    with (HANDS / name).open() as f:
        rows = list(csv.DictReader(f))
    ours = reader(HANDS / name)
    palm = "landmark_20" if "tx_left_landmark_20_device" in rows[0] else "palm"
    for n, row in enumerate(rows):
        assert ours.times_ns[n] == int(row["tracking_timestamp_us"]) * 1000
        for h, hand in enumerate(("left", "right")):
            assert ours.present[n, h] == (float(row[f"{hand}_tracking_confidence"]) > 0)
            expected = [float(row[f"t{a}_{hand}_{palm}_device"]) for a in "xyz"]
            np.testing.assert_array_equal(ours.points_device[n, h], expected)
    assert (~ours.present).any()  # these samples contain confidence -1 rows


def test_real_vrs_through_the_converter(tmp_path) -> None:
    """The real 20 Hz VRS with synthetic MPS files written over its time span: frames land on
    the 30 Hz grid (nearest frame, repeated), and labels follow the device's own extrinsic."""
    pytest.importorskip("projectaria_tools")
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from test_aria_convert import expected_chunk

    from lerobot_egobridge import cli
    from lerobot_egobridge.aria import sample as sa
    from lerobot_egobridge.aria.vrs import VrsRgbSource

    source = VrsRgbSource(SAMPLES / "recording.vrs", (480, 640))
    ts = source.timestamps_ns
    spec = sa.AriaSampleSpec(n_frames=12, start_s=ts[0] * 1e-9)
    session = tmp_path / "rec"
    (session / "mps_rec_vrs" / "slam").mkdir(parents=True)
    (session / "mps_rec_vrs" / "hand_tracking").mkdir()
    (session / "rec.vrs").symlink_to(SAMPLES / "recording.vrs")
    sa.write_trajectory_csv(session / "mps_rec_vrs" / "slam" / "closed_loop_trajectory.csv", sa.pose_times_ns(spec))
    sa.write_hand_tracking_csv(
        session / "mps_rec_vrs" / "hand_tracking" / "hand_tracking_results.csv", spec, sa.hand_times_ns(spec)
    )
    out = tmp_path / "ds"
    code = cli.main(["convert-aria", "--session", str(session), "--out", str(out), "--repo-id", "local/vrs",
                     "--hands", "right"])
    assert code == 0
    ds = LeRobotDataset("local/vrs", root=out)
    ticks = ts[0] + np.round(np.arange(11) * 1e9 / 30).astype(np.int64)
    nearest = np.abs(ts[None, :] - ticks[:, None]).argmin(axis=1)
    assert ds.meta.total_frames == 11 and len(set(nearest.tolist())) == 8  # 8 frames spread over 11 ticks
    frames = ds.hf_dataset.with_format("numpy")[:]
    for k, idx in enumerate(nearest):
        exp, pad = expected_chunk(spec, int(ts[idx]), int(ts[nearest[-1]]), 1, source.T_device_camera)
        np.testing.assert_array_equal(frames["action_is_pad"][k], pad)
        np.testing.assert_allclose(frames["action"][k][~pad], exp[~pad], atol=1e-5, rtol=0)
    stored = ds[4]["observation.images.ego"].numpy().transpose(1, 2, 0) * 255
    assert np.abs(stored - source.read(int(nearest[4]))).mean() < 6  # the same frame, through h264
