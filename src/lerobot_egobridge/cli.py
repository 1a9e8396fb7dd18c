"""`lerobot-egobridge <verb>`: the plugin's own command line.

Each verb lives in its own module that exposes ``add_parser(subparsers)``; the parser
it adds sets ``func`` to a callable taking the parsed namespace and returning an exit
code. Listing the modules here (not importing them) keeps ``--help`` fast and lets one
broken optional dependency fail only its own verb.
"""

from __future__ import annotations

import argparse
import importlib
import sys

VERB_MODULES: tuple[str, ...] = (
    "lerobot_egobridge.synthetic_demo",
    "lerobot_egobridge.collect_pusht",
    "lerobot_egobridge.eval_pusht",
    "lerobot_egobridge.convert.cli_aria",
    "lerobot_egobridge.convert.cli_samples",
    "lerobot_egobridge.convert.cli_viperx",
    "lerobot_egobridge.hub",
    "lerobot_egobridge.collect_viperx",
)


class CliError(Exception):
    """A user-facing failure: printed as one line, exit code 2."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="lerobot-egobridge", description=__doc__.splitlines()[0])
    subparsers = parser.add_subparsers(dest="verb", required=True, metavar="<verb>")
    for module_name in VERB_MODULES:
        importlib.import_module(module_name).add_parser(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except CliError as err:
        print(f"lerobot-egobridge {args.verb}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
