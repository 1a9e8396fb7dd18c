"""`lerobot-egobridge <verb>`: the plugin's front door.

Each verb group lives in its own module exposing ``add_parser(subparsers)``; the parsers it adds
set ``func`` to a callable taking the parsed namespace and returning an exit code. The modules
hold argparse and printing only; the work is done by the domain packages. Listing the modules
here (importing them only to build the parser) keeps one broken optional dependency from taking
down the other verbs. An :class:`~lerobot_egobridge.errors.EgoBridgeError` becomes one line on
stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from lerobot_egobridge.errors import EgoBridgeError

VERB_MODULES: tuple[str, ...] = (
    "lerobot_egobridge.cli.demo",
    "lerobot_egobridge.cli.presets",
    "lerobot_egobridge.cli.pusht",
    "lerobot_egobridge.cli.viperx",
    "lerobot_egobridge.cli.aria",
    "lerobot_egobridge.cli.samples",
    "lerobot_egobridge.cli.hub",
    "lerobot_egobridge.cli.analyze",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="lerobot-egobridge", description=__doc__.splitlines()[0])
    subparsers = parser.add_subparsers(dest="verb", required=True, metavar="<verb>")
    for module_name in VERB_MODULES:
        importlib.import_module(module_name).add_parser(subparsers)
    return parser


class _WarningLine(logging.Handler):
    """The plugin's warnings (e.g. a recording kept in part) as one line each on stderr."""

    def __init__(self, verb: str) -> None:
        super().__init__(logging.WARNING)
        self.verb = verb

    def emit(self, record: logging.LogRecord) -> None:
        print(f"lerobot-egobridge {self.verb}: warning: {record.getMessage()}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logger = logging.getLogger("lerobot_egobridge")
    handler, propagate = _WarningLine(args.verb), logger.propagate
    logger.addHandler(handler)
    logger.propagate = False  # LeRobot gives the root logger a handler at import: say it once
    try:
        return int(args.func(args) or 0)
    except EgoBridgeError as err:
        print(f"lerobot-egobridge {args.verb}: error: {err}", file=sys.stderr)
        return 2
    finally:
        logger.removeHandler(handler)
        logger.propagate = propagate


if __name__ == "__main__":
    sys.exit(main())
