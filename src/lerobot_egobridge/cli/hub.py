"""``lerobot-egobridge push DIR --repo-id ID``: share a converted dataset on a hub."""

from __future__ import annotations

import argparse
from pathlib import Path


def _push(args: argparse.Namespace) -> int:
    from lerobot_egobridge.datasets.hub import push_dataset

    url = push_dataset(args.dir, args.repo_id, private=args.private, branch=args.branch)
    print(f"pushed {args.dir} to {url}")
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("push", help="upload a local LeRobotDataset to the hub (HF_ENDPOINT, HF_TOKEN)")
    p.add_argument("dir", type=Path, help="dataset folder (as written by convert-aria / convert-viperx)")
    p.add_argument("--repo-id", required=True)
    p.add_argument("--private", action="store_true")
    p.add_argument("--branch", default=None)
    p.set_defaults(func=_push)
