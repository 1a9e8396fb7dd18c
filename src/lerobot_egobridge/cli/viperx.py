"""``lerobot-egobridge collect-viperx`` and ``convert-viperx``: robot (and simulated human) ViperX datasets."""

from __future__ import annotations

import argparse
from pathlib import Path

from lerobot_egobridge.cli.common import add_conversion_args, image_size, positive_int, repo_id
from lerobot_egobridge.evaluation import DEMO_SEED


def _quadrant_list(text: str) -> tuple[int, ...]:
    try:
        values = tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a comma-separated list like 0,1,2, got {text!r}") from None
    if not values or any(v not in range(4) for v in values):
        raise argparse.ArgumentTypeError(f"quadrants must be in 0..3, got {text!r}")
    return values


def _collect(args: argparse.Namespace) -> int:
    from lerobot_egobridge.viperx.collect import HUMAN_SEED_OFFSET, collect

    seed = args.seed if args.seed is not None else DEMO_SEED + (HUMAN_SEED_OFFSET if args.embodiment == "human" else 0)
    tried = collect(
        Path(args.out),
        repo_id(args),
        args.task,
        args.embodiment,
        args.episodes,
        args.quadrants,
        seed,
        args.height,
        args.width,
        args.overwrite,
        args.perturb_std,
        args.workers,
    )
    print(f"wrote {args.episodes} {args.task}/{args.embodiment} episodes ({tried} seeds tried) to {args.out}")
    return 0


def _convert(args: argparse.Namespace) -> int:
    from lerobot_egobridge.cli.common import report_conversion
    from lerobot_egobridge.viperx.recordings.convert import ViperxOptions, convert_recordings, infer_format

    opts = ViperxOptions(
        format=args.format or infer_format(args.input),
        image_hw=args.image_size,
        max_joint_gap_ms=args.max_joint_gap_ms,
        max_camera_age_ms=args.max_camera_age_ms,
        task=args.task,
    )
    record = convert_recordings(
        args.input,
        args.extrinsics,
        opts,
        args.out,
        repo_id(args),
        workers=args.workers,
        overwrite=args.overwrite,
        resume=args.resume,
    )
    report_conversion(args, record)
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    c = subparsers.add_parser(
        "collect-viperx",
        help="scripted bimanual ViperX demos (robot or human embodiment) as a LeRobotDataset",
        description="Scripted ViperX demos (robot or human) as a LeRobotDataset.",
    )
    c.add_argument("--task", choices=("quadrants", "relay"), default="quadrants")
    c.add_argument("--embodiment", choices=("robot", "human"), required=True)
    c.add_argument("--quadrants", type=_quadrant_list, default=(0, 1, 2, 3), help="e.g. 0,1,2 (quadrants task)")
    c.add_argument("--episodes", type=positive_int, required=True)
    c.add_argument("--out", required=True, help="dataset folder to create")
    c.add_argument("--repo-id", default=None, help="dataset repo id, e.g. me/viperx_robot (default: local/<out name>)")
    c.add_argument("--seed", type=int, default=None,
                   help=f"first episode seed (default {DEMO_SEED}; human demos 20000 above it, scenes of their own)")
    c.add_argument("--height", type=positive_int, default=240, help="image height (native 480)")
    c.add_argument("--width", type=positive_int, default=320, help="image width (native 640)")
    c.add_argument("--overwrite", action="store_true", help="replace --out if it exists")
    c.add_argument("--perturb-std", type=float, default=0.0,
                   help="robot only: push the arms off the expert's path by this std (m) while recording, "
                        "so the demos show how to get back (default 0: the expert's own path)")
    c.add_argument("--workers", type=positive_int, default=1,
                   help="expert rollouts in this many processes (the same episodes as one; each process "
                        "starts its own MuJoCo scene, so it pays off for long collections)")
    c.set_defaults(func=_collect)

    p = subparsers.add_parser(
        "convert-viperx", help="ViperX MCAP / ALOHA HDF5 episodes -> LeRobotDataset (robot embodiment)"
    )
    p.add_argument("--input", type=Path, required=True, help="one episode file or a folder of them")
    p.add_argument("--format", choices=["mcap", "hdf5"], default=None, help="default: from the file names")
    p.add_argument(
        "--extrinsics",
        type=Path,
        required=True,
        help='JSON {"left": 4x4, "right": 4x4} or .npy (2,4,4): ego camera pose in each arm base frame',
    )
    p.add_argument("--image-size", type=image_size, default=(480, 640), help="HEIGHTxWIDTH, default 480x640")
    p.add_argument("--max-joint-gap-ms", type=float, default=100.0, help="joint samples further apart end the episode")
    p.add_argument("--max-camera-age-ms", type=float, default=150.0, help="older camera frames end the episode")
    add_conversion_args(p)
    p.set_defaults(func=_convert)
