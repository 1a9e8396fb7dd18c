"""Shared fixtures: tiny synthetic datasets built once per session, a lerobot CLI runner, and a loader for the
repository's scripts (benchmarks/, examples/), which are not in the package."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("TOKENIZERS_PARALLELISM", "false")
os.environ.setdefault("MUJOCO_GL", "osmesa")  # mujoco picks its GL backend at import

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"
BIN = Path(sys.executable).parent
TINY_PRESET = REPO / "configs" / "policy" / "egobridge_tiny.json"


def load_script(path: str, name: str, monkeypatch: pytest.MonkeyPatch) -> ModuleType:
    """The script at ``REPO / path`` as module ``name``, registered in sys.modules until the test ends (its
    dataclasses look their module up there)."""
    spec = importlib.util.spec_from_file_location(name, REPO / path)
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, name, module)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="session")
def synthetic_data(tmp_path_factory) -> dict[str, Path]:
    """Robot (ego + wrist, 14-d), human (ego only, 6-d per-frame) and human with stored chunks."""
    from lerobot_egobridge.datasets.synthetic import make_human_dataset, make_robot_dataset

    root = tmp_path_factory.mktemp("synthetic")
    make_robot_dataset(root / "robot", "local/robot")
    make_human_dataset(root / "human", "local/human")
    make_human_dataset(root / "human_chunks", "local/human_chunks", precomputed_chunks=5)
    return {"robot": root / "robot", "human": root / "human", "human_chunks": root / "human_chunks"}


def run_cli(args: list[str], *, timeout: float = 600, env: dict | None = None) -> subprocess.CompletedProcess:
    """Run a console script of this venv; output is kept for the assertion message."""
    full_env = {**os.environ, "HF_HUB_OFFLINE": "1", **(env or {})}
    cmd = [str(BIN / args[0]), *args[1:]] if (BIN / args[0]).exists() else args
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=full_env, cwd=REPO)


def train_args(data: dict[str, Path], out: Path, *extra: str, human: str | None = "human") -> list[str]:
    args = [
        "lerobot-train",
        f"--config_path={TINY_PRESET}",
        "--dataset.repo_id=local/robot",
        f"--dataset.root={data['robot']}",
        f"--output_dir={out}",
    ]
    if human is not None:
        args += [f"--policy.human_repo_id=local/{human}", f"--policy.human_root={data[human]}"]
    return args + list(extra)
