"""Many recordings into one dataset in worker processes: a worker that dies is a one-line error, and the
output is left as it was (with ``resume``, the recordings already converted are kept for the rerun)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from lerobot_egobridge.datasets.parts import DatasetSpec, convert_to_dataset
from lerobot_egobridge.datasets.writer import save_episode
from lerobot_egobridge.errors import EgoBridgeError

SPEC = DatasetSpec("local/parts", 10, {"x": {"dtype": "float32", "shape": (1,), "names": None}}, "test")


def _convert(job: str, dataset, show_progress: bool) -> dict:
    """A "recording" (its name, as the resume plan keys jobs by path) of ``int(job)`` frames; a negative one
    kills its process (the OOM killer, a crashed decoder)."""
    frames = int(job)
    if frames < 0:
        os._exit(3)
    for i in range(frames):
        dataset.add_frame({"x": np.array([i], dtype=np.float32), "task": "count"})
    save_episode(dataset)
    return {"frames": frames, "episodes": 1}


@pytest.mark.parametrize("resume", [False, True])
def test_a_dead_conversion_process_is_one_error_naming_the_output_and_writes_nothing(tmp_path: Path, resume: bool):
    out = tmp_path / "dataset"
    with pytest.raises(EgoBridgeError, match=rf"^{out}: a conversion process died"):
        convert_to_dataset(out, ["3", "4", "-1", "5"], _convert, SPEC, {}, "recordings", workers=2, resume=resume)
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == ([".dataset.resume"] if resume else [])


def test_processes_write_what_one_process_writes(tmp_path: Path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    frames = {}
    for workers in (1, 2):
        record = convert_to_dataset(tmp_path / f"w{workers}", ["3", "4", "5"], _convert, SPEC, {}, "recordings",
                                    workers=workers)  # fmt: skip
        assert record["total_frames"] == 12 and record["total_episodes"] == 3
        dataset = LeRobotDataset(SPEC.repo_id, root=tmp_path / f"w{workers}")
        frames[workers] = [(int(r["episode_index"]), float(r["x"])) for r in dataset.hf_dataset.with_format(None)]  # a scalar there
    assert frames[1] == frames[2] == [(e, float(i)) for e, n in enumerate((3, 4, 5)) for i in range(n)]
