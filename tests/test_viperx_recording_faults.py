"""Real-world recording faults in convert-viperx: a bag cut off mid-write keeps what was recorded,
a killed multi-recording conversion resumes to the same dataset, and the defaults need no flags."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import BIN
from lerobot_egobridge import cli


@pytest.fixture(scope="module")
def samples(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("vx") / "samples"
    assert cli.main(["make-sample", "viperx", "--out", str(root), "--count", "3"]) == 0
    return root


def _convert(samples: Path, source: Path, out: Path, *extra: str) -> int:
    return cli.main(["convert-viperx", "--input", str(source), "--extrinsics", str(samples / "extrinsics.json"),
                     "--out", str(out), "--image-size", "48x64", *extra])  # fmt: skip


def _frames(root: Path) -> dict[str, np.ndarray]:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset(f"local/{root.name}", root=root).hf_dataset.with_format("numpy")[:]


def test_a_bag_cut_off_mid_write_converts_its_intact_prefix_with_a_warning(samples, tmp_path, capsys):
    bag = tmp_path / "cut" / "episode_0.mcap"
    bag.parent.mkdir()
    data = (samples / "mcap" / "episode_0.mcap").read_bytes()
    bag.write_bytes(data[: int(len(data) * 0.6)])  # no footer, no summary, the last chunk torn
    assert _convert(samples, samples / "mcap" / "episode_0.mcap", tmp_path / "full") == 0
    capsys.readouterr()
    assert _convert(samples, bag, tmp_path / "cut_ds") == 0  # --format inferred, --repo-id defaulted
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    warnings = [line for line in err if "cut off mid-write" in line]
    assert len(warnings) == 1 and str(bag) in warnings[0], err
    full, cut = _frames(tmp_path / "full"), _frames(tmp_path / "cut_ds")
    n = len(cut["observation.state"])
    assert 0 < n < len(full["observation.state"])
    assert f"the {n / 50:.1f} s that were recorded intact" in warnings[0]
    for key in ("observation.state", "action", "action.joints"):
        np.testing.assert_array_equal(cut[key], full[key][:n])  # the same ticks, values as recorded


def _run_cli(args: list[str]) -> subprocess.Popen:
    env = {**os.environ, "HF_HUB_OFFLINE": "1"}
    return subprocess.Popen([str(BIN / "lerobot-egobridge"), *args], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip


def _run_cli_to_end(args: list[str]) -> str:
    """Run the CLI to its end; its stdout, once it exited 0."""
    proc = _run_cli(args)
    out, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err[-3000:]
    return out


def test_a_killed_conversion_resumes_to_the_dataset_an_uninterrupted_run_writes(samples, tmp_path):
    args = ["convert-viperx", "--input", str(samples / "mcap"), "--extrinsics", str(samples / "extrinsics.json"),
            "--image-size", "48x64", "--resume"]  # fmt: skip
    killed = tmp_path / "killed"
    work = tmp_path / ".killed.resume"
    proc = _run_cli([*args, "--out", str(killed)])
    deadline = time.monotonic() + 300
    while not (work / "parts" / "00000.json").is_file():  # the first recording is finished
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not killed.exists() and (work / "plan.json").is_file()

    # The rerun keeps the finished recording and converts the rest.
    assert "resuming: 1 of 3 recordings already converted" in _run_cli_to_end([*args, "--out", str(killed)])
    assert killed.is_dir() and not work.exists()

    # The uninterrupted run in a fresh process too, as the resumed one: late in the full suite an in-process
    # conversion's videos have differed from a fresh process's (CI, 2026-12-20, twice, by up to 34 levels;
    # run alone, fresh processes wrote byte-identical videos; cause not found).
    whole = tmp_path / "whole"
    _run_cli_to_end([*args, "--out", str(whole)])
    plain = tmp_path / "plain"
    assert _convert(samples, samples / "mcap", plain) == 0
    files = sorted(p.relative_to(whole) for p in whole.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(killed) for p in killed.rglob("*") if p.is_file())
    for rel in files:  # data and meta byte for byte (JSON: key order aside); videos by their decoded frames below
        if rel.suffix == ".json":
            assert json.loads((whole / rel).read_text()) == json.loads((killed / rel).read_text()), rel
        elif rel.suffix != ".mp4":  # mp4s: by their decoded frames, below
            assert (whole / rel).read_bytes() == (killed / rel).read_bytes(), rel
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    # Decoded frames within 16 levels (a margin: fresh processes have written identical videos); a dropped or
    # shifted frame still fails wherever it and the frame it stands for differ by more than 32 levels somewhere.
    w, k = LeRobotDataset("local/whole", root=whole), LeRobotDataset("local/killed", root=killed)
    assert len(w) == len(k)
    for i in range(len(w)):
        a, b = w[i], k[i]
        for cam in w.meta.camera_keys:
            levels = int(((a[cam] - b[cam]).abs() * 255).round().max())
            assert levels <= 16, f"frame {i}, {cam}: decoded frames differ by up to {levels} levels"
    a, b = _frames(plain), _frames(killed)
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])


def test_resume_refuses_a_work_folder_left_by_other_inputs(samples, tmp_path, capsys):
    out = tmp_path / "ds"
    work = tmp_path / ".ds.resume"
    work.mkdir()
    (work / "plan.json").write_text('{"record": {}, "recordings": ["elsewhere.mcap"]}')
    assert _convert(samples, samples / "mcap", out, "--resume") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(work) in err[0] and "other recordings or options" in err[0]
    assert not out.exists()
    shutil.rmtree(work)
