"""Running stock ``lerobot-train`` as a subprocess and reading what it logged.

The demo trains exactly as a user would, through LeRobot's own entry point: this module builds that
command, runs it, and turns its ``step:N key:value ...`` log lines into rows (the studies read
their own runs' logs with ``parse_step_logs``).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

from lerobot_egobridge.errors import EgoBridgeError


def parse_step_logs(output: str) -> list[dict[str, str]]:
    """The key:value pairs of lerobot-train's 'step:N ...' log lines."""
    return [dict(re.findall(r"(\w+):(\S+)", "step:" + line.split(" step:", 1)[1])) for line in output.splitlines()
            if " step:" in line]


def train_on_synthetic(out: Path, config_path: Path, steps: int, alignment: str) -> list[dict[str, str]]:
    """Co-train on two tiny synthetic datasets made under ``out``; returns the logged rows.

    The checkpoint lands in ``out/train/checkpoints/last/pretrained_model``.
    """
    from lerobot_egobridge.datasets.synthetic import make_human_dataset, make_robot_dataset

    if not config_path.is_file():
        raise EgoBridgeError(f"{config_path}: train preset not found")
    if (out / "train").exists():
        raise EgoBridgeError(f"{out / 'train'}: already exists; pick a fresh --out")
    make_robot_dataset(out / "robot", "local/egobridge_demo_robot")
    make_human_dataset(out / "human", "local/egobridge_demo_human")
    cmd = [
        str(Path(sys.executable).parent / "lerobot-train"),
        f"--config_path={config_path}",
        "--dataset.repo_id=local/egobridge_demo_robot",
        f"--dataset.root={out / 'robot'}",
        "--policy.human_repo_id=local/egobridge_demo_human",
        f"--policy.human_root={out / 'human'}",
        f"--policy.alignment={alignment}",
        f"--steps={steps}",
        f"--save_freq={steps}",
        f"--output_dir={out / 'train'}",
    ]
    result = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "HF_HUB_OFFLINE": "1"})
    if result.returncode != 0:
        sys.stderr.write(result.stderr[-4000:])
        raise EgoBridgeError(f"lerobot-train exited with {result.returncode}")
    return parse_step_logs(result.stdout + result.stderr)
