"""``lerobot-egobridge convert-aria``: Aria sessions -> one LeRobotDataset (human embodiment)."""

from __future__ import annotations

import argparse
from pathlib import Path

from lerobot_egobridge.cli.common import add_conversion_args, image_size, repo_id, report_conversion


def _convert(args: argparse.Namespace) -> int:
    from lerobot_egobridge.aria.session import AriaOptions, convert_sessions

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
    record = convert_sessions(
        args.session, opts, args.out, repo_id(args), workers=args.workers, overwrite=args.overwrite, resume=args.resume
    )
    report_conversion(args, record)
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("convert-aria", help="Aria VRS/mp4 + MPS sessions -> LeRobotDataset (human embodiment)")
    p.add_argument("--session", type=Path, action="append", required=True, help="session folder (repeatable)")
    p.add_argument("--hands", choices=["both", "left", "right"], default="both", help="default: both")
    p.add_argument("--image-size", type=image_size, default=(480, 640), help="HEIGHTxWIDTH, default 480x640")
    p.add_argument("--hand-point", choices=["palm", "wrist"], default="palm")
    p.add_argument(
        "--min-confidence", type=float, default=0.0, help="hand confidence must exceed this (MPS: -1 = missing)"
    )
    p.add_argument("--pose-gap-ms", type=float, default=20.0, help="max spacing of device poses to interpolate across")
    p.add_argument("--hand-gap-ms", type=float, default=100.0, help="max spacing of hand samples to interpolate across")
    p.add_argument("--focal", type=float, default=None, help="linear focal length in px (default 266.5 at 480 rows)")
    add_conversion_args(p)
    p.set_defaults(func=_convert)
