"""``lerobot-egobridge convert-aria``: Aria sessions -> one LeRobotDataset."""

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


def run(args: argparse.Namespace) -> int:
    from lerobot_egobridge.convert.aria import (
        AriaOptions,
        aria_features,
        convert_session,
        find_session,
    )
    from lerobot_egobridge.convert.parts import DatasetSpec, convert_all

    if args.workers < 1:
        raise CliError(f"--workers: must be >= 1, got {args.workers}")
    sessions = [find_session(path) for path in args.session]
    opts = AriaOptions(
        hands=args.hands,
        image_hw=args.image_size,
        pose_gap_ms=args.pose_gap_ms,
        hand_gap_ms=args.hand_gap_ms,
        hand_point=args.hand_point,
        min_confidence=args.min_confidence,
        focal_px=args.focal,
        task=args.task,
    )
    with atomic_dir(args.out, args.overwrite) as work:
        spec = DatasetSpec(args.repo_id, opts.fps, aria_features(opts.hands, opts.image_hw, opts.horizon), "aria_human")
        summaries = convert_all(sessions, functools.partial(convert_session, opts=opts), spec, work, args.workers)
        record = {
            "converter": "convert-aria",
            "options": {k: v for k, v in vars(opts).items()},
            "sessions": summaries,
            "total_frames": sum(s["frames"] for s in summaries),
            "total_episodes": sum(s["episodes"] for s in summaries),
        }
        (work / "result" / CONVERSION_RECORD).write_text(json.dumps(record, indent=1))
    finish(args.out, args, record)
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("convert-aria", help="Aria VRS/mp4 + MPS sessions -> LeRobotDataset (human embodiment)")
    p.add_argument("--session", type=Path, action="append", required=True, help="session folder (repeatable)")
    p.add_argument("--hands", choices=["both", "left", "right"], required=True)
    p.add_argument("--image-size", type=parse_image_size, default=(480, 640), help="HEIGHTxWIDTH, default 480x640")
    p.add_argument("--hand-point", choices=["palm", "wrist"], default="palm")
    p.add_argument(
        "--min-confidence", type=float, default=0.0, help="hand confidence must exceed this (MPS: -1 = missing)"
    )
    p.add_argument("--pose-gap-ms", type=float, default=20.0, help="max spacing of device poses to interpolate across")
    p.add_argument("--hand-gap-ms", type=float, default=100.0, help="max spacing of hand samples to interpolate across")
    p.add_argument("--focal", type=float, default=None, help="linear focal length in px (default 266.5 at 480 rows)")
    add_common_output_args(p)
    p.set_defaults(func=run)
