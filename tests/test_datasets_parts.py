"""Many recordings into one dataset in worker processes: a worker that dies is a one-line error, and the
output is left as it was (with ``resume``, the recordings already converted are kept, and a rerun ends the job)."""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest

from lerobot_egobridge.datasets.parts import DatasetSpec, convert_to_dataset
from lerobot_egobridge.datasets.writer import save_episode
from lerobot_egobridge.errors import EgoBridgeError

SPEC = DatasetSpec("local/parts", 10, {"x": {"dtype": "float32", "shape": (1,), "names": None}}, "test")


def _convert(job: str, dataset, show_progress: bool) -> dict:
    """A "recording" ``<folder>/<n>`` of n frames (the resume plan keys jobs by path). While ``<job>.die``
    exists its process is killed instead (the OOM killer, a crashed decoder)."""
    if Path(job + ".die").exists():
        os._exit(3)
    frames = int(Path(job).name)
    for i in range(frames):
        dataset.add_frame({"x": np.array([i], dtype=np.float32), "task": "count"})
    save_episode(dataset)
    return {"frames": frames, "episodes": 1}


def _frames(root: Path) -> list[tuple[int, float]]:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    rows = LeRobotDataset(SPEC.repo_id, root=root).hf_dataset.with_format(None)
    return [(int(r["episode_index"]), float(r["x"])) for r in rows]  # the table holds a (1,) feature as a scalar


@pytest.mark.parametrize("resume", [False, True])
def test_a_dead_conversion_process_is_one_error_naming_the_output_and_writes_nothing(tmp_path, capsys, resume):
    recordings = tmp_path / "recordings"
    recordings.mkdir()
    jobs = [str(recordings / n) for n in ("3", "4", "5", "6")]
    Path(jobs[2] + ".die").touch()
    out = tmp_path / "dataset"
    with pytest.raises(EgoBridgeError, match=rf"^{re.escape(str(out))}: a conversion process died"):
        convert_to_dataset(out, jobs, _convert, SPEC, {}, "recordings", workers=2, resume=resume)
    assert not out.exists()
    if not resume:
        assert sorted(p.name for p in tmp_path.iterdir()) == ["recordings"]
        return
    assert list((tmp_path / ".dataset.resume" / "parts").glob("*.json"))  # what was converted is kept
    Path(jobs[2] + ".die").unlink()
    capsys.readouterr()
    record = convert_to_dataset(out, jobs, _convert, SPEC, {}, "recordings", workers=2, resume=True)
    assert "resuming:" in capsys.readouterr().out
    assert record["total_frames"] == 18 and not (tmp_path / ".dataset.resume").exists()
    assert _frames(out) == [(e, float(i)) for e, n in enumerate((3, 4, 5, 6)) for i in range(n)]


def test_processes_write_what_one_process_writes(tmp_path: Path):
    jobs = [str(tmp_path / n) for n in ("3", "4", "5")]
    for workers in (1, 2):
        record = convert_to_dataset(tmp_path / f"w{workers}", jobs, _convert, SPEC, {}, "recordings", workers=workers)
        assert record["total_frames"] == 12 and record["total_episodes"] == 3
        assert _frames(tmp_path / f"w{workers}") == [(e, float(i)) for e, n in enumerate((3, 4, 5)) for i in range(n)]
