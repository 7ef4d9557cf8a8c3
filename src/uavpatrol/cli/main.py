"""The ``uavpatrol`` console entry point: collects the subcommands of ``uavpatrol.cli``."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

import uavpatrol
import uavpatrol.cli
from uavpatrol.cli.extras import NEEDS_TRAINING, require_training_extra
from uavpatrol.errors import UserError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="uavpatrol",
        description="Teach a drone to patrol roads by watching a person walk them.",
    )
    parser.add_argument("--version", action="version", version=f"uavpatrol {uavpatrol.__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module_info in sorted(pkgutil.iter_modules(uavpatrol.cli.__path__), key=lambda m: m.name):
        if module_info.name in ("main",) or module_info.name.startswith("_"):
            continue
        module = importlib.import_module(f"uavpatrol.cli.{module_info.name}")
        register = getattr(module, "register", None)
        if register is not None:
            register(subparsers)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "handler", None):
        parser.print_help()
        return 2
    try:
        if args.command in NEEDS_TRAINING:
            require_training_extra(f"uavpatrol {args.command}", NEEDS_TRAINING[args.command])
        result = args.handler(args)
    except UserError as exc:
        print(f"uavpatrol: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("uavpatrol: interrupted", file=sys.stderr)
        return 130
    return int(result or 0)


if __name__ == "__main__":
    sys.exit(main())
