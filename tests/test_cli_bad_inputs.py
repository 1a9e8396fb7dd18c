"""Corpus of broken inputs: each must give exit code 2, one error line naming the file,
and leave nothing at --out (nor a temp folder beside it)."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from lerobot_egobridge import cli
from lerobot_egobridge.aria.sample import AriaSampleSpec, write_aria_sample

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data" / "aria_samples"



@pytest.fixture(scope="module")
def pristine_aria(tmp_path_factory) -> Path:
    return write_aria_sample(tmp_path_factory.mktemp("pristine") / "session", AriaSampleSpec(n_frames=24))


MPS = Path("mps_sample_vrs")
TRAJ = MPS / "slam" / "closed_loop_trajectory.csv"
HANDS = MPS / "hand_tracking" / "hand_tracking_results.csv"


def _edit_csv(path: Path, edit: Callable[[pd.DataFrame], pd.DataFrame]) -> None:
    edit(pd.read_csv(path, dtype=str)).to_csv(path, index=False)


def _truncate(path: Path, keep: float) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])


def _set_cell(column: str, row: int, value: str) -> Callable[[pd.DataFrame], pd.DataFrame]:
    def edit(df: pd.DataFrame) -> pd.DataFrame:
        df.loc[row, column] = value
        return df

    return edit


def _scale_column(column: str, factor: int) -> Callable[[pd.DataFrame], pd.DataFrame]:
    def edit(df: pd.DataFrame) -> pd.DataFrame:
        df[column] = (df[column].astype(np.int64) * factor).astype(str)
        return df

    return edit


# name -> (mutation of a copied session folder, file the error must name, words it must contain)
ARIA_CASES: dict[str, tuple[Callable[[Path], None], str, str]] = {
    "missing MPS folder": (lambda s: shutil.rmtree(s / MPS), "mps_sample_vrs", "MPS folder not found"),
    "no recording": (lambda s: [p.unlink() for p in s.glob("sample.*")], "session", "no .vrs recording"),
    "renamed pose column": (
        lambda s: _edit_csv(s / TRAJ, lambda d: d.rename(columns={"ty_world_device": "y_world_device"})),
        str(TRAJ),
        "missing column 'ty_world_device'",
    ),
    "NaN pose": (
        lambda s: _edit_csv(s / TRAJ, _set_cell("qx_world_device", 5, "nan")),
        str(TRAJ),
        "row 7 column 'qx_world_device'",
    ),
    "non-unit quaternion": (
        lambda s: _edit_csv(s / TRAJ, _set_cell("qw_world_device", 3, "3.0")),
        str(TRAJ),
        "not unit length",
    ),
    "non-monotonic pose timestamps": (
        lambda s: _edit_csv(s / TRAJ, _set_cell("tracking_timestamp_us", 10, "1")),
        str(TRAJ),
        "not strictly increasing",
    ),
    "pose timestamps in ns": (
        lambda s: _edit_csv(s / TRAJ, _scale_column("tracking_timestamp_us", 1000)),
        str(TRAJ),
        "look like nanoseconds",
    ),
    "hand timestamps in ns": (
        lambda s: _edit_csv(s / HANDS, _scale_column("tracking_timestamp_us", 1000)),
        str(HANDS),
        "look like nanoseconds",
    ),
    "missing confidence column": (
        lambda s: _edit_csv(s / HANDS, lambda d: d.drop(columns=["right_tracking_confidence"])),
        str(HANDS),
        "missing column 'right_tracking_confidence'",
    ),
    "truncated hand CSV": (lambda s: _truncate(s / HANDS, 0.5), str(HANDS), "is not a finite number"),
    "empty pose CSV": (
        lambda s: (s / TRAJ).write_text((s / TRAJ).read_text().splitlines()[0] + "\n"),
        str(TRAJ),
        "no data rows",
    ),
    "no hand file": (lambda s: (s / HANDS).unlink(), "hand_tracking", "neither hand_tracking_results.csv"),
    "fewer timestamps than video frames": (
        lambda s: _edit_csv(s / "sample.frames.csv", lambda d: d.iloc[:-3]),
        "sample.mp4",
        "24 video frames but sample.frames.csv lists 21",
    ),
    "frame timestamps in us": (
        lambda s: _edit_csv(
            s / "sample.frames.csv",
            lambda d: d.assign(capture_timestamp_ns=(d.capture_timestamp_ns.astype(np.int64) // 1000).astype(str)),
        ),
        "sample.frames.csv",
        "expected nanoseconds",
    ),
    "truncated mp4": (lambda s: _truncate(s / "sample.mp4", 0.4), "sample.mp4", ""),
    "camera extrinsic 3x4": (
        lambda s: (s / "sample.camera.json").write_text(
            '{"T_device_camera": [[1,0,0,0],[0,1,0,0],[0,0,1,0]], "width": 640, "height": 480}'
        ),
        "sample.camera.json",
        "must be a finite 4x4 matrix",
    ),
    "hands from another recording": (
        lambda s: _edit_csv(s / HANDS, _scale_column("tracking_timestamp_us", 3)),
        str(HANDS),
        "no overlap with the RGB frames",
    ),
}


def _assert_clean_failure(code: int, err: str, out: Path, names: str, words: str) -> None:
    lines = [line for line in err.strip().splitlines() if line.startswith("lerobot-egobridge")]
    assert code == 2, err[-2000:]
    assert len(lines) == 1, err[-2000:]
    assert names in lines[0] and words in lines[0], lines[0]
    assert not out.exists()
    assert not list(out.parent.glob(f".{out.name}.partial-*"))


@pytest.mark.parametrize("case", sorted(ARIA_CASES))
def test_bad_aria_session(case: str, pristine_aria: Path, tmp_path: Path, capsys) -> None:
    mutate, names, words = ARIA_CASES[case]
    session = tmp_path / "session"
    shutil.copytree(pristine_aria, session)
    mutate(session)
    out = tmp_path / "out" / "ds"
    code = cli.main(
        ["convert-aria", "--session", str(session), "--out", str(out), "--repo-id", "local/bad", "--hands", "both"]
    )
    _assert_clean_failure(code, capsys.readouterr().err, out, names, words)


@pytest.mark.skipif(not SHARED.is_dir(), reason="real Aria samples not present")
@pytest.mark.parametrize("case", ["truncated VRS", "real VRS with another recording's MPS"])
def test_bad_real_vrs(case: str, tmp_path: Path, capsys) -> None:
    pytest.importorskip("projectaria_tools")
    session = tmp_path / "rec"
    session.mkdir()
    shutil.copytree(SHARED / "mps", session / "mps_rec_vrs")
    (session / "mps_rec_vrs" / "hand_tracking" / "wrist_and_palm_poses.csv").unlink()
    shutil.copy(
        SHARED / "mps" / "hand_tracking" / "wrist_and_palm_poses_v2.csv",
        session / "mps_rec_vrs" / "hand_tracking" / "wrist_and_palm_poses.csv",
    )
    shutil.copy(SHARED / "recording.vrs", session / "rec.vrs")
    if case == "truncated VRS":
        _truncate(session / "rec.vrs", 0.3)
        names, words = "rec.vrs", ""
    else:
        names, words = "closed_loop_trajectory.csv", "no overlap with the RGB frames"
    out = tmp_path / "ds"
    code = cli.main(
        ["convert-aria", "--session", str(session), "--out", str(out), "--repo-id", "local/bad", "--hands", "right"]
    )
    _assert_clean_failure(code, capsys.readouterr().err, out, names, words)


def test_unwritable_output(pristine_aria: Path, tmp_path: Path, capsys) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    out = blocker / "ds"
    code = cli.main(
        [
            "convert-aria",
            "--session",
            str(pristine_aria),
            "--out",
            str(out),
            "--repo-id",
            "local/bad",
            "--hands",
            "left",
        ]
    )
    _assert_clean_failure(code, capsys.readouterr().err, out, str(out), "cannot create the parent folder")


def test_existing_output_is_kept_unless_overwrite(pristine_aria: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "ds"
    out.mkdir()
    (out / "keep.txt").write_text("user data")
    code = cli.main(
        ["convert-aria", "--session", str(pristine_aria), "--out", str(out), "--repo-id", "local/x", "--hands", "left"]
    )
    assert code == 2 and "already exists" in capsys.readouterr().err
    assert (out / "keep.txt").read_text() == "user data"


def test_failure_after_a_written_session_leaves_nothing(pristine_aria: Path, tmp_path: Path, capsys) -> None:
    """The first session converts fully before the second fails: still no output, no temp."""
    bad = tmp_path / "bad"
    shutil.copytree(pristine_aria, bad)
    _truncate(bad / "sample.mp4", 0.5)
    stale = tmp_path / ".ds.partial-999999999-x"  # left by an interrupted run (dead pid)
    (stale / "result" / "meta").mkdir(parents=True)
    out = tmp_path / "ds"
    code = cli.main(
        [
            "convert-aria",
            "--session",
            str(pristine_aria),
            "--session",
            str(bad),
            "--out",
            str(out),
            "--repo-id",
            "local/x",
            "--hands",
            "both",
        ]
    )
    _assert_clean_failure(code, capsys.readouterr().err, out, "sample.mp4", "")


# ---------------------------------------------------------------- ViperX (MCAP / HDF5)


@pytest.fixture(scope="module")
def pristine_viperx(tmp_path_factory) -> Path:
    from lerobot_egobridge.viperx.recordings.sample import write_viperx_samples

    root = tmp_path_factory.mktemp("pristine_vx") / "vx"
    write_viperx_samples(root, 1)
    return root


def _rewrite_mcap(path: Path, log_time: Callable[[str, int, int], int | None]) -> None:
    """Copy an MCAP record by record; ``log_time(topic, n, t)`` gives the new time or None to drop."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with path.open("rb") as f:
        reader = make_reader(f)
        metadata = [(m.name, dict(m.metadata)) for m in reader.iter_metadata()]
        records = list(reader.iter_messages(log_time_order=False))
    counts: dict[str, int] = {}
    with path.open("wb") as f:
        writer = Writer(f)
        writer.start(profile="ros2", library="test")
        schemas, channels = {}, {}
        for name, meta in metadata:
            writer.add_metadata(name, meta)
        for schema, channel, message in records:
            n = counts[channel.topic] = counts.get(channel.topic, -1) + 1
            t = log_time(channel.topic, n, message.log_time)
            if t is None:
                continue
            if schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                channels[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding, schemas[schema.id]
                )
            writer.add_message(channels[channel.id], log_time=t, data=message.data, publish_time=t)
        writer.finish()


def _edit_h5(path: Path, edit: Callable) -> None:
    import h5py

    with h5py.File(path, "r+") as f:
        edit(f)


def _replace_h5(key: str, data: Callable) -> Callable:
    def edit(f) -> None:
        new = data(f[key][()])
        del f[key]
        f.create_dataset(key, data=new)

    return edit


def _set_column(a: np.ndarray, column: int, value: float) -> np.ndarray:
    a = a.copy()
    a[:, column] = value
    return a


def _degrees_in_arm_joints(a: np.ndarray) -> np.ndarray:
    a = a.copy()
    a[:, [*range(6), *range(7, 13)]] = np.degrees(a[:, [*range(6), *range(7, 13)]])
    return a


def _extrinsics_json(text: str) -> Callable[[Path], None]:
    return lambda root: (root / "extrinsics.json").write_text(text)


EGO = "/cam_high/compressed"
MCAP_FILE, H5_FILE = Path("mcap/episode_0.mcap"), Path("hdf5/episode_0.hdf5")
VIPERX_CASES: dict[str, tuple[str, Callable[[Path], None], str, str]] = {
    "MCAP cut off before any joint message": (
        "mcap",
        lambda r: _truncate(r / MCAP_FILE, 0.01),
        "episode_0.mcap",
        "not a readable MCAP episode",
    ),
    "MCAP without leader_right": (
        "mcap",
        lambda r: _rewrite_mcap(r / MCAP_FILE, lambda topic, n, t: None if "leader_right" in topic else t),
        "episode_0.mcap",
        "no /leader_right/joint_states messages",
    ),
    "MCAP ego stamps go back": (
        "mcap",
        lambda r: _rewrite_mcap(r / MCAP_FILE, lambda topic, n, t: t - 80_000_000 if topic == EGO and n == 20 else t),
        "episode_0.mcap",
        "not strictly increasing",
    ),
    "MCAP ego stamps in us": (
        "mcap",
        lambda r: _rewrite_mcap(r / MCAP_FILE, lambda topic, n, t: t // 1000 if topic == EGO else t),
        "episode_0.mcap",
        "expected nanoseconds",
    ),
    "truncated HDF5": ("hdf5", lambda r: _truncate(r / H5_FILE, 0.5), "episode_0.hdf5", "HDF5 file cut short"),
    "HDF5 without qpos": (
        "hdf5",
        lambda r: _edit_h5(r / H5_FILE, lambda f: f.__delitem__("observations/qpos")),
        "episode_0.hdf5",
        "missing dataset 'observations/qpos'",
    ),
    "HDF5 action shorter than qpos": (
        "hdf5",
        lambda r: _edit_h5(r / H5_FILE, _replace_h5("action", lambda a: a[:-5])),
        "episode_0.hdf5",
        "qpos has 100 rows but action has 95",
    ),
    "HDF5 camera shorter than qpos": (
        "hdf5",
        lambda r: _edit_h5(r / H5_FILE, _replace_h5("observations/images/cam_left_wrist", lambda a: a[:-1])),
        "episode_0.hdf5",
        "has 99 frames but qpos has 100",
    ),
    "HDF5 NaN joint": (
        "hdf5",
        lambda r: _edit_h5(
            r / H5_FILE,
            _replace_h5("observations/qpos", lambda a: np.where(np.arange(len(a))[:, None] == 7, np.nan, a)),
        ),
        "episode_0.hdf5",
        "row 7 is not finite",
    ),
    "HDF5 joints in degrees": (
        "hdf5",
        lambda r: _edit_h5(r / H5_FILE, _replace_h5("observations/qpos", _degrees_in_arm_joints)),
        "episode_0.hdf5",
        "row 0: shoulder = -50.88 rad is outside the ViperX 300 limit [-1.850, 1.257] (the values look like degrees)",
    ),
    "HDF5 waist reads 1e6 rad": (
        "hdf5",
        lambda r: _edit_h5(r / H5_FILE, _replace_h5("observations/qpos", lambda a: _set_column(a, 0, 1e6))),
        "episode_0.hdf5",
        "follower left joints row 0: waist = 1e+06 rad is outside the ViperX 300 limit",
    ),
    "HDF5 leader gripper uncalibrated": (
        "hdf5",
        lambda r: _edit_h5(r / H5_FILE, _replace_h5("action", lambda a: _set_column(a, 13, 40.0))),
        "episode_0.hdf5",
        "leader right joints row 0: gripper 40",
    ),
    "extrinsics 3x4": (
        "hdf5",
        _extrinsics_json('{"left": [[1,0,0,0],[0,1,0,0],[0,0,1,0]], "right": [[1,0,0,0],[0,1,0,0],[0,0,1,0]]}'),
        "extrinsics.json",
        "got shape (2, 3, 4)",
    ),
    "extrinsics not rigid": (
        "mcap",
        _extrinsics_json(
            '{"left": [[2,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]], "right": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}'
        ),
        "extrinsics.json",
        "left extrinsic is not a rigid transform",
    ),
    "extrinsics missing arm": (
        "mcap",
        _extrinsics_json('{"left": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}'),
        "extrinsics.json",
        "KeyError",
    ),
    "empty input folder": ("hdf5", lambda r: (r / H5_FILE).unlink(), "hdf5", "no .hdf5/.h5 files"),
}


@pytest.mark.parametrize("case", sorted(VIPERX_CASES))
def test_bad_viperx_episode(case: str, pristine_viperx: Path, tmp_path: Path, capsys) -> None:
    fmt, mutate, names, words = VIPERX_CASES[case]
    root = tmp_path / "vx"
    shutil.copytree(pristine_viperx, root)
    mutate(root)
    out = tmp_path / "out" / "ds"
    code = cli.main(
        [
            "convert-viperx",
            "--input",
            str(root / fmt),
            "--format",
            fmt,
            "--extrinsics",
            str(root / "extrinsics.json"),
            "--out",
            str(out),
            "--repo-id",
            "local/bad",
        ]
    )
    _assert_clean_failure(code, capsys.readouterr().err, out, names, words)
