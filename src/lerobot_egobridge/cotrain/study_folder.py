"""A study folder that several one-thread worker processes fill together, and can be resumed.

Both simulation studies (``examples/pusht_sim``, ``examples/viperx_quadrants``) are grids of cells
(one training per method, then evaluations of its checkpoint) written into one folder. This module
holds what makes that safe: one run per folder (a lock the workers inherit), workers that claim
cells by creating a file, and trainings that either leave a final checkpoint or are redone.
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Hashable, Sequence
from pathlib import Path
from typing import TextIO

from lerobot_egobridge.datasets.atomic import write_json
from lerobot_egobridge.errors import EgoBridgeError


def pin_settings(out: Path, settings: dict) -> None:
    """A study folder holds cells made at one set of settings: the first run records them in
    ``settings.json``, a later run (a resume) must bring the same ones, so old cells never pass as new."""
    settings = json.loads(json.dumps(settings))  # as the file will hold them (tuples become lists)
    stamp = out / "settings.json"
    if not stamp.is_file():
        if out.is_dir() and any(out.iterdir()):
            raise EgoBridgeError(f"{out}: holds results without a settings.json (made before settings were "
                                 "recorded); pass another --out or remove the folder")  # fmt: skip
        write_json(stamp, settings)
        return
    before = json.loads(stamp.read_text())
    changed = sorted(k for k in {**before, **settings} if before.get(k) != settings.get(k))
    if changed:
        raise EgoBridgeError(f"{out}: made with other settings ({', '.join(changed)} differ); "
                             "pass another --out or remove the folder")  # fmt: skip


def exit_on_signals() -> None:
    """SIGTERM / SIGHUP become ``sys.exit(143)``: ``subprocess.run`` unwinds and kills its lerobot-train, and
    ``run_workers`` stops its workers, so no training is left writing into a folder a rerun will reuse."""
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, lambda *_: sys.exit(143))


def lock_folder(out: Path) -> TextIO:
    """One study run per folder at a time: two would train the same cells into the same run folders.
    The returned file holds the lock for as long as it (or a worker that inherited it) stays open."""
    lock = (out / "study.lock").open("w")
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        raise EgoBridgeError(f"{out}: another run of this study is using the folder") from None
    return lock


def run_workers(cmd: list[str], jobs: int, out: Path, lock: TextIO) -> None:
    """Start ``jobs`` copies of ``cmd`` (one thread each) on the same study folder; the first failure, or a
    signal to this process (see ``exit_on_signals``), stops them all. They inherit the folder's lock: a rerun is refused until the
    last of them ends."""
    shutil.rmtree(out / "claims", ignore_errors=True)
    (out / "claims").mkdir()
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    workers = [subprocess.Popen(cmd, env=env, pass_fds=(lock.fileno(),)) for _ in range(jobs)]
    try:
        while None in (codes := [w.poll() for w in workers]) and not any(codes):
            time.sleep(2)
    finally:
        for w in workers:
            if w.poll() is None:
                w.terminate()  # a worker turns SIGTERM into an exit that stops its lerobot-train too
        for w in workers:
            w.wait()
    if any(codes):
        raise EgoBridgeError(f"a study worker failed (exit {next(c for c in codes if c)})")


def work_cells(out: Path, cells: Sequence[tuple[Hashable, ...]], ready: Callable[[tuple], bool],
               do: Callable[[tuple], None]) -> None:  # fmt: skip
    """One worker's loop: take the first pending cell that is ``ready`` (its checkpoint exists), claim it
    with a file under ``out/claims`` (so no two workers take it), ``do`` it; until no cell is left."""
    pending = list(cells)
    while pending:
        available = [cell for cell in pending if ready(cell)]
        if not available:
            time.sleep(5)  # another worker is training the checkpoint these cells need
            continue
        cell = available[0]
        pending.remove(cell)
        try:
            (out / "claims" / "__".join(map(str, cell))).open("x").close()
        except FileExistsError:
            continue  # another worker has it
        do(cell)


def train_once(cmd: list[str], run_dir: Path, log: Path, timing: Path, stale: Sequence[Path], steps: int) -> Path:
    """Run ``lerobot-train`` (``cmd``, whose ``--output_dir`` is ``run_dir``) unless its final checkpoint exists.
    A run folder without one is an interrupted run and is trained anew; ``stale`` reports of the checkpoint
    about to be replaced are removed first; wall time and steps/s go to ``timing``. Returns the checkpoint."""
    ckpt = run_dir / "checkpoints" / "last" / "pretrained_model"
    if ckpt.is_dir():
        return ckpt
    if run_dir.exists():
        print(f"restarting the interrupted training in {run_dir}", flush=True)
        shutil.rmtree(run_dir)  # lerobot-train refuses an existing output_dir without --resume
    for report in stale:
        report.unlink(missing_ok=True)
    run_dir.parent.mkdir(parents=True, exist_ok=True)
    print("$", " ".join(cmd), flush=True)
    start = time.time()
    with log.open("w") as f:
        env = {**os.environ, "HF_HUB_OFFLINE": "1"}
        code = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT, env=env).returncode
    wall = time.time() - start
    if code != 0:
        raise EgoBridgeError(f"{run_dir}: lerobot-train failed (exit {code}); see {log}")
    if not ckpt.is_dir():
        raise EgoBridgeError(f"{run_dir}: lerobot-train ended without a final checkpoint; see {log}")
    write_json(timing, {"train_wall_s": round(wall, 1), "steps": steps, "steps_per_s": round(steps / wall, 3),
                        "command": cmd})  # fmt: skip
    return ckpt
