"""convert-viperx on synthetic MCAP / ALOHA HDF5 episodes (make-sample viperx): joints on
the 50 Hz grid, cartesian actions equal to MuJoCo's gym-aloha model seen through the
extrinsics, camera frames chosen latest-at-or-before with their age recorded."""

from __future__ import annotations

from pathlib import Path

import gym_aloha
import mujoco
import numpy as np
import pytest

from lerobot_egobridge import cli
from lerobot_egobridge.viperx.recordings import sample as sv
from lerobot_egobridge.viperx.rig import EE_OFFSET, JOINT_NAMES, pose_to_xyz_euler

ALOHA_XML = Path(gym_aloha.__file__).parent / "assets" / "bimanual_viperx_transfer_cube.xml"
CAMERAS = ("ego", "wrist_left", "wrist_right")



def mujoco_actions(q_cmd: np.ndarray) -> np.ndarray:
    """Reference (T, 14): ee_gripper_link pose from MuJoCo's own kinematics, in the camera frame."""
    model = mujoco.MjModel.from_xml_path(str(ALOHA_XML))
    data = mujoco.MjData(model)
    ext = sv.extrinsics()
    out = np.zeros((len(q_cmd), 14))
    for a, side in enumerate(("left", "right")):
        adr = [model.jnt_qposadr[model.joint(f"vx300s_{side}/{n}").id] for n in JOINT_NAMES]
        for k, q in enumerate(q_cmd[:, 7 * a : 7 * a + 6]):
            data.qpos[adr] = q
            mujoco.mj_kinematics(model, data)
            poses = []
            for body in (f"vx300s_{side}", f"vx300s_{side}/gripper_link"):
                pose = np.eye(4)
                pose[:3, :3], pose[:3, 3] = data.body(body).xmat.reshape(3, 3), data.body(body).xpos
                poses.append(pose)
            ee = poses[1] @ np.array([[1, 0, 0, EE_OFFSET], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
            cam_ee = np.linalg.inv(ext[a]) @ np.linalg.inv(poses[0]) @ ee
            out[k, 7 * a : 7 * a + 6] = pose_to_xyz_euler(cam_ee)
        out[:, 7 * a + 3 : 7 * a + 6] = np.unwrap(out[:, 7 * a + 3 : 7 * a + 6], axis=0)
        out[:, 7 * a + 6] = q_cmd[:, 7 * a + 6]
    return out


def assert_actions(frames: dict, t_s: np.ndarray) -> None:
    np.testing.assert_allclose(frames["action.joints"], sv.leader_q(t_s), atol=2e-5)
    np.testing.assert_allclose(frames["observation.state"], sv.follower_q(t_s), atol=2e-5)
    ref = mujoco_actions(sv.leader_q(t_s))
    for a in range(2):
        np.testing.assert_allclose(frames["action"][:, 7 * a : 7 * a + 3], ref[:, 7 * a : 7 * a + 3], atol=1e-5, rtol=0)
        np.testing.assert_allclose(
            frames["action"][:, 7 * a + 3 : 7 * a + 7], ref[:, 7 * a + 3 : 7 * a + 7], atol=1e-4, rtol=0
        )


@pytest.fixture(scope="module")
def samples(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("vx") / "samples"
    assert cli.main(["make-sample", "viperx", "--out", str(root)]) == 0
    return root


def _load(root: Path, repo: str):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset(repo, root=root)
    return ds, ds.hf_dataset.with_format("numpy")[:]


def test_mcap_episode(samples: Path, tmp_path: Path) -> None:
    out = tmp_path / "ds"
    assert (
        cli.main(
            [
                "convert-viperx",
                "--input",
                str(samples / "mcap"),
                "--format",
                "mcap",
                "--extrinsics",
                str(samples / "extrinsics.json"),
                "--out",
                str(out),
                "--repo-id",
                "local/vx_mcap",
            ]
        )
        == 0
    )
    ds, frames = _load(out, "local/vx_mcap")
    starts = [sv.joint_times_ns(r, a)[0] for r in ("follower", "leader") for a in ("left", "right")]
    start = max(*starts, *(sv.camera_times_ns(c)[0] for c in CAMERAS))
    ticks = start + np.arange(ds.meta.total_frames) * 20_000_000
    assert (
        ds.fps == 50
        and ds.meta.total_frames == 100
        and ticks[-1] <= min(sv.joint_times_ns(r, a)[-1] for r in ("follower", "leader") for a in ("left", "right"))
    )
    assert_actions(frames, (ticks - sv.START_NS) * 1e-9)
    for c, cam in enumerate(CAMERAS):
        cam_t = sv.camera_times_ns(cam)
        shown = cam_t[np.searchsorted(cam_t, ticks, side="right") - 1]
        np.testing.assert_allclose(frames["camera_age_s"][:, c], (ticks - shown) * 1e-9, atol=1e-6)
        # The shown frame's white disc sits where the sample drew it at that frame's time.
        for k in (10, 57):
            image = ds[k][f"observation.images.{cam}"].numpy().min(axis=0)
            cols = np.nonzero(image[240] > 0.85)[0]
            expected_x = int(((shown[k] - sv.START_NS) * 1e-9 / sv.DURATION_S) * 600) + 20
            assert abs(cols.mean() - expected_x) < 3, (cam, k)
    assert frames["camera_age_s"][:, 0].max() > 0.02  # 30 Hz ego on a 50 Hz grid is visibly stale


def test_hdf5_folder(samples: Path, tmp_path: Path) -> None:
    """Compressed 100-step and raw 10-step ALOHA files -> one dataset, episodes in file order."""
    folder = tmp_path / "in"
    folder.mkdir()
    (folder / "episode_0.hdf5").write_bytes((samples / "hdf5" / "episode_0.hdf5").read_bytes())
    sv.write_hdf5_episode(folder / "episode_1.hdf5", n_steps=10, compress=False)
    out = tmp_path / "ds"
    assert (
        cli.main(
            [
                "convert-viperx",
                "--input",
                str(folder),
                "--format",
                "hdf5",
                "--extrinsics",
                str(samples / "extrinsics.json"),
                "--out",
                str(out),
                "--repo-id",
                "local/vx_h5",
            ]
        )
        == 0
    )
    ds, frames = _load(out, "local/vx_h5")
    assert (ds.meta.total_episodes, ds.meta.total_frames) == (2, 110)
    t_s = np.concatenate([np.arange(100), np.arange(10)]) * 0.02
    np.testing.assert_array_equal(frames["episode_index"], [0] * 100 + [1] * 10)
    # Inputs are float32 in the file, so compare each episode against its own rounding.
    for ep in (slice(0, 100), slice(100, 110)):
        sub = {k: frames[k][ep] for k in ("action", "action.joints", "observation.state")}
        assert_actions(sub, t_s[ep])
    assert (frames["camera_age_s"] == 0).all()  # HDF5 carries no timestamps
    raw = ds[105]["observation.images.wrist_left"].numpy()
    assert raw.shape == (3, 480, 640) and raw[1].max() > 0.7  # camera 1 draws in the green channel
