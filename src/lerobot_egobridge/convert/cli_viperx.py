"""``lerobot-egobridge convert-viperx``: ViperX MCAP / ALOHA HDF5 episodes -> one LeRobotDataset."""

from __future__ import annotations

import argparse
import functools
import json
from pathlib import Path

from lerobot_egobridge.cli import CliError
from lerobot_egobridge.convert.atomic import atomic_dir
from lerobot_egobridge.convert.cli_common import (
    CONVERSION_RECORD,
    add_common_output_args,
    finish,
    parse_image_size,
)


def _inputs(path: Path, fmt: str) -> list[Path]:
    suffixes = (".mcap",) if fmt == "mcap" else (".hdf5", ".h5")
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise CliError(f"{path}: input not found")
    files = sorted(p for p in path.iterdir() if p.suffix in suffixes)
    if not files:
        raise CliError(f"{path}: no {'/'.join(suffixes)} files in the folder")
    return files


def run(args: argparse.Namespace) -> int:
    from lerobot_egobridge.convert.parts import DatasetSpec, convert_all
    from lerobot_egobridge.convert.viperx import (
        FPS,
        ViperxOptions,
        convert_episode,
        viperx_features,
    )
    from lerobot_egobridge.convert.viperx_episode import read_extrinsics

    if args.workers < 1:
        raise CliError(f"--workers: must be >= 1, got {args.workers}")
    extrinsics = read_extrinsics(args.extrinsics)
    files = _inputs(args.input, args.format)
    opts = ViperxOptions(
        format=args.format,
        image_hw=args.image_size,
        max_joint_gap_ms=args.max_joint_gap_ms,
        max_camera_age_ms=args.max_camera_age_ms,
        task=args.task,
    )
    with atomic_dir(args.out, args.overwrite) as work:
        jobs = [(f, extrinsics) for f in files]
        spec = DatasetSpec(args.repo_id, FPS, viperx_features(opts.image_hw), "viperx_bimanual")
        summaries = convert_all(jobs, functools.partial(convert_episode, opts=opts), spec, work, args.workers)
        record = {
            "converter": "convert-viperx",
            "options": dict(vars(opts)),
            "extrinsics": {"file": str(args.extrinsics), "T_base_camera": extrinsics.tolist()},
            "episodes": summaries,
            "total_frames": sum(s["frames"] for s in summaries),
            "total_episodes": sum(s["episodes"] for s in summaries),
        }
        (work / "result" / CONVERSION_RECORD).write_text(json.dumps(record, indent=1))
    finish(args.out, args, record)
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "convert-viperx", help="ViperX MCAP / ALOHA HDF5 episodes -> LeRobotDataset (robot embodiment)"
    )
    p.add_argument("--input", type=Path, required=True, help="one episode file or a folder of them")
    p.add_argument("--format", choices=["mcap", "hdf5"], required=True)
    p.add_argument(
        "--extrinsics",
        type=Path,
        required=True,
        help='JSON {"left": 4x4, "right": 4x4} or .npy (2,4,4): ego camera pose in each arm base frame',
    )
    p.add_argument("--image-size", type=parse_image_size, default=(480, 640), help="HEIGHTxWIDTH, default 480x640")
    p.add_argument("--max-joint-gap-ms", type=float, default=100.0, help="joint samples further apart end the episode")
    p.add_argument("--max-camera-age-ms", type=float, default=150.0, help="older camera frames end the episode")
    add_common_output_args(p)
    p.set_defaults(func=run)
