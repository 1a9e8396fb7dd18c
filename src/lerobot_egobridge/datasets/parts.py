"""Many recordings -> one LeRobotDataset.

With one worker every recording is appended to the output dataset in turn. With more,
each recording is converted in its own process into a lossless part dataset (cameras as
PNG), and the main process appends the parts in input order and encodes the video once.
LeRobot's ``aggregate_datasets`` is not used: in 0.6.1 it cannot copy 2-D features such
as the Aria action chunk (its pandas/arrow round trip fails), and LeRobot's writer is
single-process, so this is how conversion runs in parallel.
"""

from __future__ import annotations

import json
import multiprocessing
import shutil
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from lerobot_egobridge.datasets.atomic import atomic_dir
from lerobot_egobridge.datasets.writer import CONVERSION_RECORD, new_dataset, save_episode
from lerobot_egobridge.errors import EgoBridgeError, process_death_named

# convert_one(job, dataset, show_progress) appends the job's episodes to an open dataset
# and returns a small JSON-able summary.
ConvertOne = Callable[[Any, Any, bool], dict]


@dataclass(frozen=True)
class DatasetSpec:
    repo_id: str
    fps: int
    features: dict
    robot_type: str


def _convert_part(convert_one: ConvertOne, job: Any, root: Path, spec: DatasetSpec, show_progress: bool = False) -> dict:
    with new_dataset(spec.repo_id, spec.fps, spec.features, root, spec.robot_type, lossless=True) as dataset:
        return convert_one(job, dataset, show_progress)


def _append_part(root: Path, dataset: Any, spec: DatasetSpec) -> None:
    """Copy every frame of a finalized lossless part into ``dataset``, episode by episode."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    part = LeRobotDataset(spec.repo_id, root=root)
    rows = part.hf_dataset.with_format(None)
    tasks = part.meta.tasks.sort_values("task_index").index.tolist()
    keys = list(spec.features)
    episode = None
    for row in rows:
        if episode is not None and row["episode_index"] != episode:
            save_episode(dataset)
        episode = row["episode_index"]
        frame = {"task": tasks[row["task_index"]]}
        for key in keys:
            ft = spec.features[key]
            if ft["dtype"] == "video":
                frame[key] = np.asarray(row[key], dtype=np.uint8)
            else:  # the table holds a (1,) feature as a scalar
                frame[key] = np.asarray(row[key], dtype=ft["dtype"]).reshape(ft["shape"])
        dataset.add_frame(frame)
    if episode is not None:
        save_episode(dataset)


def convert_to_dataset(
    out: Path,
    jobs: Sequence[Any],
    convert_one: ConvertOne,
    spec: DatasetSpec,
    record: dict,
    summaries_key: str,
    *,
    workers: int = 1,
    overwrite: bool = False,
    resume: bool = False,
) -> dict:
    """Convert ``jobs`` into one dataset at ``out`` (all or nothing) and return its record.

    The record, ``record`` plus the per-job summaries (under ``summaries_key``) and totals, is saved inside the dataset
    (``CONVERSION_RECORD``) so a dataset always says how it was made. ``resume=True`` keeps each
    finished recording in a work folder beside ``out`` that survives a failure or a kill, and a
    rerun with the same inputs and options continues after the last finished one (see
    :func:`_convert_resumably`).
    """
    if workers < 1:
        raise EgoBridgeError(f"--workers: must be >= 1, got {workers}")
    with process_death_named(str(out.absolute()), "conversion"):  # a worker killed (out of memory, a signal)
        if resume:
            return _convert_resumably(out.absolute(), jobs, convert_one, spec, record, summaries_key, workers, overwrite)
        with atomic_dir(out, overwrite) as work:
            summaries = _convert_all(jobs, convert_one, spec, work, workers)
            return _finish_record(work / "result", record, summaries_key, summaries)


def _finish_record(result: Path, record: dict, summaries_key: str, summaries: list[dict]) -> dict:
    record = {
        **record,
        summaries_key: summaries,
        "total_frames": sum(s["frames"] for s in summaries),
        "total_episodes": sum(s["episodes"] for s in summaries),
    }
    (result / CONVERSION_RECORD).write_text(json.dumps(record, indent=1))
    return record


def _job_key(job: Any) -> str:
    """What names a recording in the resume plan: its path (viperx jobs are (path, extrinsics))."""
    job = job[0] if isinstance(job, tuple) else job
    return str(Path(getattr(job, "root", job)).resolve())


def _write_json(path: Path, value: Any) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(value))
    tmp.replace(path)


def _convert_resumably(
    out: Path,
    jobs: Sequence[Any],
    convert_one: ConvertOne,
    spec: DatasetSpec,
    record: dict,
    summaries_key: str,
    workers: int,
    overwrite: bool,
) -> dict:
    """Each recording becomes a finalized lossless part in ``.<out>.resume/parts`` with a summary
    file beside it once complete; parts already complete are kept. When all are, the parts are
    appended in input order into the dataset and encoded, exactly as an uninterrupted run, and the
    result replaces ``out``; only then is the work folder removed."""
    if out.exists() and not overwrite:
        raise EgoBridgeError(f"{out}: already exists (pass --overwrite to replace it)")
    work = out.parent / f".{out.name}.resume"
    plan = json.loads(json.dumps({"record": record, "recordings": [_job_key(j) for j in jobs]}))
    plan_file = work / "plan.json"
    if plan_file.is_file() and json.loads(plan_file.read_text()) != plan:
        raise EgoBridgeError(
            f"{work}: left by a conversion with other recordings or options; rerun that one, or delete the folder"
        )
    try:
        (work / "parts").mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise EgoBridgeError(f"{out}: cannot create {work} ({err.strerror})") from None
    _write_json(plan_file, plan)
    parts = [work / "parts" / f"{i:05d}" for i in range(len(jobs))]
    done = [p.with_name(p.name + ".json") for p in parts]
    pending = [i for i in range(len(jobs)) if not done[i].is_file()]
    if len(pending) < len(jobs):
        print(f"resuming: {len(jobs) - len(pending)} of {len(jobs)} recordings already converted in {work}", flush=True)
    for i in pending:
        shutil.rmtree(parts[i], ignore_errors=True)  # a part a kill left half-written
    if workers == 1 or len(pending) <= 1:
        for i in pending:
            _write_json(done[i], _convert_part(convert_one, jobs[i], parts[i], spec, show_progress=True))
    else:
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=min(workers, len(pending)), mp_context=ctx) as pool:
            futures = {pool.submit(_convert_part, convert_one, jobs[i], parts[i], spec): i for i in pending}
            try:
                for future in tqdm(as_completed(futures), total=len(futures), desc="recordings", unit="rec"):
                    _write_json(done[futures[future]], future.result())
            except BaseException:
                pool.shutdown(cancel_futures=True)  # the finished parts are kept for the rerun
                raise
    summaries = [json.loads(d.read_text()) for d in done]

    result = work / "result"
    shutil.rmtree(result, ignore_errors=True)  # an assembly a kill interrupted
    with new_dataset(spec.repo_id, spec.fps, spec.features, result, spec.robot_type) as dataset:
        for part in tqdm(parts, desc="assembling", unit="rec"):
            _append_part(part, dataset, spec)
    record = _finish_record(result, record, summaries_key, summaries)
    replaced = work / "replaced"
    shutil.rmtree(replaced, ignore_errors=True)  # left by a kill between the two renames
    if out.exists():
        out.rename(replaced)
    result.rename(out)
    shutil.rmtree(work, ignore_errors=True)
    return record


def _convert_all(
    jobs: Sequence[Any], convert_one: ConvertOne, spec: DatasetSpec, work: Path, workers: int
) -> list[dict]:
    """Write ``work/result`` (finalized) from all jobs; summaries come back in job order."""
    result = work / "result"
    workers = max(1, min(workers, len(jobs)))
    with new_dataset(spec.repo_id, spec.fps, spec.features, result, spec.robot_type) as dataset:
        if workers == 1:
            return [convert_one(job, dataset, True) for job in jobs]
        return _convert_in_processes(jobs, convert_one, spec, work, workers, dataset)


def _convert_in_processes(
    jobs: Sequence[Any], convert_one: ConvertOne, spec: DatasetSpec, work: Path, workers: int, dataset: Any
) -> list[dict]:
    summaries = []
    # spawn: forking a process that already holds torch/codec threads is unsafe.
    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures: list[Future] = [
            pool.submit(_convert_part, convert_one, job, work / "parts" / f"{i:05d}", spec)
            for i, job in enumerate(jobs)
        ]
        try:
            for i, future in enumerate(tqdm(futures, desc="recordings", unit="rec")):
                summaries.append(future.result())
                part = work / "parts" / f"{i:05d}"
                _append_part(part, dataset, spec)
                shutil.rmtree(part)
        except BaseException:
            pool.shutdown(cancel_futures=True)  # waits for running parts to stop writing
            raise
    return summaries
