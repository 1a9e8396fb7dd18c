"""All-or-nothing output folders: a conversion is built in a hidden temp folder beside the
target and renamed into place only when it is complete, so a failed or interrupted run
never leaves a folder that loads as a valid dataset, and a rerun starts clean."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from lerobot_egobridge.errors import EgoBridgeError


def _owner_alive(partial: Path) -> bool:
    """Temp folders are named ``.<out>.partial-<pid>-<random>``; is that pid still running?"""
    try:
        pid = int(partial.name.rsplit(".partial-", 1)[1].split("-", 1)[0])
        os.kill(pid, 0)
    except (ValueError, IndexError, ProcessLookupError):
        return False
    except PermissionError:
        return True
    return True


@contextmanager
def atomic_dir(out: Path, overwrite: bool = False) -> Iterator[Path]:
    """Yield an empty work folder; the caller must leave its result in ``<work>/result``.

    On success ``<work>/result`` replaces ``out``; on any exception (or Ctrl-C) the work
    folder is deleted and ``out`` is left as it was.
    """
    out = out.absolute()
    if out.exists() and not overwrite:
        raise EgoBridgeError(f"{out}: already exists (pass --overwrite to replace it)")
    if out.exists() and not out.is_dir():
        raise EgoBridgeError(f"{out}: exists and is not a folder")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise EgoBridgeError(f"{out}: cannot create the parent folder ({err.strerror})") from None
    if not os.access(out.parent, os.W_OK | os.X_OK):
        raise EgoBridgeError(f"{out}: output folder {out.parent} is not writable")
    for stale in out.parent.glob(f".{out.name}.partial-*"):
        if not _owner_alive(stale):  # left by an interrupted run
            shutil.rmtree(stale, ignore_errors=True)
    try:
        work = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-{os.getpid()}-", dir=out.parent))
    except OSError as err:
        raise EgoBridgeError(f"{out}: cannot create a temp folder beside it ({err.strerror})") from None
    try:
        yield work
        result = work / "result"
        if not result.is_dir():
            raise RuntimeError("conversion finished without a result folder")
        if out.exists():
            out.rename(work / "replaced")
        result.rename(out)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def write_json(path: Path, obj: object) -> None:
    """Write JSON through a temp file renamed into place: a kill mid-write leaves the old file or none,
    never a torn one that a resumed study would read as finished."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.partial-{os.getpid()}")
    try:
        tmp.write_text(json.dumps(obj, indent=1))
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
