"""``lerobot-egobridge make-sample aria|viperx``: synthetic recordings in the real input
formats, with known ground truth, to try the converters without hardware."""

from __future__ import annotations

import argparse
from pathlib import Path

from lerobot_egobridge.datasets.atomic import atomic_dir
from lerobot_egobridge.errors import EgoBridgeError


def run(args: argparse.Namespace) -> int:
    if args.count < 1:
        raise EgoBridgeError(f"--count: must be >= 1, got {args.count}")
    with atomic_dir(args.out, args.overwrite) as work:
        result = work / "result"
        result.mkdir()
        if args.kind == "aria":
            from lerobot_egobridge.aria.sample import (
                AriaSampleSpec,
                write_aria_sample,
            )

            for i in range(args.count):
                write_aria_sample(result / f"session_{i:03d}", AriaSampleSpec(seed=i))
        else:
            from lerobot_egobridge.viperx.recordings.sample import write_viperx_samples

            write_viperx_samples(result, args.count)
    print(f"wrote {args.count} synthetic {args.kind} recording(s) to {args.out}")
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("make-sample", help="write small synthetic Aria or ViperX recordings (real formats)")
    p.add_argument("kind", choices=["aria", "viperx"])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--count", type=int, default=1, help="number of sessions / episodes")
    p.add_argument("--overwrite", action="store_true")
    p.set_defaults(func=run)
