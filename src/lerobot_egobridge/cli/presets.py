"""``lerobot-egobridge presets``: the shipped presets and the path to pass to ``--config_path``."""

from __future__ import annotations

import argparse


def _list(args: argparse.Namespace) -> int:
    from lerobot_egobridge.presets import list_presets

    for kind, paths in list_presets().items():
        print(f"{kind}:")
        for path in paths:
            print(f"  {path.stem:<36} {path}")
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("presets", help="list the shipped train/env presets with their paths")
    p.set_defaults(func=_list)
