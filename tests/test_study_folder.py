"""The study-folder machinery both simulation studies share: one run per folder, cells claimed once,
trainings that leave a final checkpoint or are redone."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest

from lerobot_egobridge.cotrain.study_folder import lock_folder, run_workers, train_once, work_cells
from lerobot_egobridge.errors import EgoBridgeError


def test_a_locked_folder_refuses_a_second_run_until_the_first_lets_go(tmp_path):
    lock = lock_folder(tmp_path)
    # another process (as a second `run_study.py` would be) cannot take it
    probe = ("import sys; from pathlib import Path; from lerobot_egobridge.cotrain.study_folder import lock_folder\n"
             "from lerobot_egobridge.errors import EgoBridgeError\n"
             "try: lock_folder(Path(sys.argv[1]))\nexcept EgoBridgeError as e: sys.exit(str(e))")  # fmt: skip
    refused = subprocess.run([sys.executable, "-c", probe, str(tmp_path)], capture_output=True, text=True)
    assert refused.returncode == 1 and "another run of this study is using the folder" in refused.stderr
    lock.close()
    assert subprocess.run([sys.executable, "-c", probe, str(tmp_path)]).returncode == 0


def test_workers_take_each_ready_cell_once(tmp_path):
    (tmp_path / "claims").mkdir()
    (tmp_path / "claims" / "eval__A__x").touch()  # taken by another worker already
    done = []
    cells = [("train", "A", ""), ("eval", "A", "x"), ("eval", "A", "y")]
    work_cells(tmp_path, cells, lambda cell: True, done.append)
    assert done == [("train", "A", ""), ("eval", "A", "y")]
    done.clear()
    work_cells(tmp_path, cells, lambda cell: True, done.append)  # a second worker finds nothing left
    assert done == []


def test_a_cell_waits_until_its_checkpoint_exists(tmp_path):
    (tmp_path / "claims").mkdir()
    done = []

    def do(cell: tuple) -> None:
        done.append(cell)
        if cell[0] == "train":
            (tmp_path / "ckpt").mkdir()

    cells = [("eval", "A", "x"), ("train", "A", "")]  # the evaluation comes first but is not ready
    work_cells(tmp_path, cells, lambda cell: cell[0] == "train" or (tmp_path / "ckpt").is_dir(), do)
    assert done == [("train", "A", ""), ("eval", "A", "x")]


def test_the_first_failing_worker_stops_the_others(tmp_path):
    lock = lock_folder(tmp_path)
    # the first worker to claim "first" fails; the other would sleep a minute
    worker = ("import sys, time; from pathlib import Path; p = Path(sys.argv[1]) / 'claims' / 'first'\n"
              "try: p.open('x').close()\nexcept FileExistsError: time.sleep(60)\nelse: time.sleep(1); sys.exit(3)")  # fmt: skip
    start = time.time()
    with pytest.raises(EgoBridgeError, match=r"a study worker failed \(exit 3\)"):
        run_workers([sys.executable, "-c", worker, str(tmp_path)], 2, tmp_path, lock)
    assert time.time() - start < 30  # the sleeper was stopped, not waited for
    lock.close()


def fake_train(run_dir, make_checkpoint: bool = True) -> list[str]:
    """A stand-in for lerobot-train: writes (or not) the final checkpoint under --output_dir."""
    code = f"from pathlib import Path; p = Path({str(run_dir)!r})\n"
    code += "(p / 'checkpoints/last/pretrained_model').mkdir(parents=True)\n" if make_checkpoint else "p.mkdir()\n"
    return [sys.executable, "-c", code + "print('step:1 loss:0.5')"]


def test_train_once_redoes_an_interrupted_run_and_drops_stale_reports(tmp_path):
    run_dir = tmp_path / "train" / "egobridge"
    (run_dir / "checkpoints" / "000100").mkdir(parents=True)  # an interrupted run: no final checkpoint
    stale = tmp_path / "egobridge__eval.json"
    stale.write_text("{}")
    log, timing = tmp_path / "train.log", tmp_path / "time.json"
    ckpt = train_once(fake_train(run_dir), run_dir, log, timing, [stale], steps=100)
    assert ckpt == run_dir / "checkpoints" / "last" / "pretrained_model" and ckpt.is_dir()
    assert not (run_dir / "checkpoints" / "000100").exists() and not stale.exists()
    assert "step:1 loss:0.5" in log.read_text() and json.loads(timing.read_text())["steps"] == 100
    # finished: a rerun leaves it alone
    assert train_once([sys.executable, "-c", "raise SystemExit(3)"], run_dir, log, timing, [], 100) == ckpt


def test_train_once_stops_on_a_run_that_leaves_no_checkpoint(tmp_path):
    run_dir = tmp_path / "run"
    with pytest.raises(EgoBridgeError, match=r"run: lerobot-train ended without a final checkpoint; see .*train.log"):
        train_once(fake_train(run_dir, make_checkpoint=False), run_dir, tmp_path / "train.log", tmp_path / "t.json", [], 1)
    assert not (tmp_path / "t.json").exists()
    with pytest.raises(EgoBridgeError, match=r"lerobot-train failed \(exit 3\)"):
        train_once([sys.executable, "-c", "raise SystemExit(3)"], tmp_path / "r2", tmp_path / "train.log",
                   tmp_path / "t.json", [], 1)  # fmt: skip
