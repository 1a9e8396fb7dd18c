"""`lerobot-egobridge demo`: co-train EgoBridge for a few CPU steps on two tiny synthetic datasets.

It builds a robot dataset (ego + wrist cameras, 14-d) and a human one (ego only, 6-d), runs stock
``lerobot-train`` on them with the tiny preset, and prints what training logged, as a table.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from lerobot_egobridge.alignment import ALIGNMENTS

COLUMNS = ("loss", "robot_bc", "human_bc", "align_loss", "latent_w2", "pair_agreement")


def markdown_table(rows: list[dict[str, str]]) -> str:
    header = ("step", *COLUMNS)
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row.get(col, "-") for col in header) + " |" for row in rows]
    return "\n".join(lines)


def _demo(args: argparse.Namespace) -> int:
    from lerobot_egobridge.cotrain.runs import train_on_synthetic
    from lerobot_egobridge.presets import preset_path

    config_path = args.config_path or preset_path("egobridge_tiny")
    with tempfile.TemporaryDirectory(prefix="egobridge_demo_") as tmp:
        out = args.out or Path(tmp)
        print(f"co-training on tiny synthetic datasets in {out} with {config_path} ...", flush=True)
        rows = train_on_synthetic(out, config_path, args.steps, args.alignment)
        print(f"\nEgoBridge ({args.alignment}) co-training, B robot + B human samples per step:\n")
        print(markdown_table(rows))
        if args.out:
            print(f"\ncheckpoint: {out / 'train' / 'checkpoints' / 'last' / 'pretrained_model'}")
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("demo", help="co-train EgoBridge a few steps on tiny synthetic data (CPU)")
    p.add_argument("--out", type=Path, default=None, help="keep datasets and checkpoint here (default: a temp dir)")
    p.add_argument("--steps", type=int, default=10)
    p.add_argument("--alignment", default="joint_ot", choices=ALIGNMENTS)
    p.add_argument("--config-path", type=Path, default=None, help="train preset (default: the shipped egobridge_tiny)")
    p.set_defaults(func=_demo)
