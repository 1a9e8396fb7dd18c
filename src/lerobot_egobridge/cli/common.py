"""Argument types and flags shared by several verbs."""

from __future__ import annotations

import argparse
from pathlib import Path


def positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def image_size(text: str) -> tuple[int, int]:
    """'480x640' -> (height, width)."""
    try:
        h, w = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"image size must be HEIGHTxWIDTH, got {text!r}") from None
    if h <= 0 or w <= 0 or h % 2 or w % 2:
        raise argparse.ArgumentTypeError(f"image size must be positive and even (h264), got {text!r}")
    return h, w


def add_conversion_args(parser: argparse.ArgumentParser) -> None:
    """Output flags of the converters (convert-aria, convert-viperx)."""
    parser.add_argument("--out", type=Path, required=True, help="dataset folder to create")
    parser.add_argument("--repo-id", default=None, help="dataset repo id, e.g. user/aria_pick (default: local/<out name>)")
    parser.add_argument("--workers", type=positive_int, default=1, help="recordings converted in parallel processes")
    parser.add_argument("--overwrite", action="store_true", help="replace --out if it exists")
    parser.add_argument(
        "--resume", action="store_true", help="keep finished recordings if the run stops; rerun to continue from there"
    )
    parser.add_argument("--task", default=None, help="task string for every episode (default: recording name)")
    parser.add_argument("--push-to-hub", action="store_true", help="upload the result with LeRobot's push_to_hub")
    parser.add_argument("--private", action="store_true", help="with --push-to-hub: create a private repo")


def repo_id(args: argparse.Namespace) -> str:
    """--repo-id, or ``local/<name of --out>`` for a dataset that stays on this machine."""
    return args.repo_id or f"local/{Path(args.out).resolve().name}"


def report_conversion(args: argparse.Namespace, record: dict) -> None:
    """Shared tail of the converters: what was written, then the optional upload."""
    print(f"wrote {record['total_frames']} frames in {record['total_episodes']} episodes to {args.out}")
    if args.push_to_hub:
        from lerobot_egobridge.datasets.hub import push_dataset

        print(f"pushed {args.out} to {push_dataset(args.out, repo_id(args), private=args.private)}")
