"""`lerobot-egobridge demo`: co-train EgoBridge for a few CPU steps on two tiny synthetic datasets.

It builds a robot dataset (ego + wrist cameras, 14-d) and a human one (ego only, 6-d), runs stock
``lerobot-train`` on them with the tiny preset, and prints what training logged, as a table.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from lerobot_egobridge.cli import CliError

PRESET = Path(__file__).resolve().parents[2] / "configs" / "policy" / "egobridge_tiny.json"
COLUMNS = ("loss", "robot_bc", "human_bc", "align_loss", "latent_w2", "pair_agreement")


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("demo", help="co-train EgoBridge a few steps on tiny synthetic data (CPU)")
    p.add_argument("--out", type=Path, default=None, help="keep datasets and checkpoint here (default: a temp dir)")
    p.add_argument("--steps", type=int, default=10)
    p.add_argument("--alignment", default="joint_ot", choices=("joint_ot", "ot", "mmd", "none"))
    p.add_argument("--config-path", type=Path, default=PRESET, help="train preset (default: egobridge_tiny.json)")
    p.set_defaults(func=run)


def parse_step_logs(output: str) -> list[dict[str, str]]:
    """The key:value pairs of lerobot-train's 'step:N ...' log lines."""
    return [dict(re.findall(r"(\w+):(\S+)", "step:" + line.split(" step:", 1)[1])) for line in output.splitlines()
            if " step:" in line]


def markdown_table(rows: list[dict[str, str]]) -> str:
    header = ("step", *COLUMNS)
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row.get(col, "-") for col in header) + " |" for row in rows]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    if not args.config_path.is_file():
        raise CliError(f"{args.config_path}: train preset not found")
    from lerobot_egobridge.synthetic_datasets import make_human_dataset, make_robot_dataset

    with tempfile.TemporaryDirectory(prefix="egobridge_demo_") as tmp:
        out = args.out or Path(tmp)
        if (out / "train").exists():
            raise CliError(f"{out / 'train'}: already exists; pick a fresh --out")
        print(f"building tiny synthetic datasets in {out} ...", flush=True)
        make_robot_dataset(out / "robot", "local/egobridge_demo_robot")
        make_human_dataset(out / "human", "local/egobridge_demo_human")
        cmd = [
            str(Path(sys.executable).parent / "lerobot-train"),
            f"--config_path={args.config_path}",
            "--dataset.repo_id=local/egobridge_demo_robot",
            f"--dataset.root={out / 'robot'}",
            "--policy.human_repo_id=local/egobridge_demo_human",
            f"--policy.human_root={out / 'human'}",
            f"--policy.alignment={args.alignment}",
            f"--steps={args.steps}",
            f"--save_freq={args.steps}",
            f"--output_dir={out / 'train'}",
        ]
        print("running:", " ".join(cmd), flush=True)
        result = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "HF_HUB_OFFLINE": "1"})
        if result.returncode != 0:
            sys.stderr.write(result.stderr[-4000:])
            raise CliError(f"lerobot-train exited with {result.returncode}")
        rows = parse_step_logs(result.stdout + result.stderr)
        print(f"\nEgoBridge ({args.alignment}) co-training, B robot + B human samples per step:\n")
        print(markdown_table(rows))
        if args.out:
            print(f"\ncheckpoint: {out / 'train' / 'checkpoints' / 'last' / 'pretrained_model'}")
    return 0
