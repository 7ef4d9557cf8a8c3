"""The ``uavpatrol`` console entry point: collects the subcommands of ``uavpatrol.cli``.

The grammar: a word that several commands share is a group (``simulate observe|map|serve``,
``label run|eval|batch|import-patrol|export-patrol``, ``patrol run|bench|compare``,
``dataset build|export|import``); a command that stands alone is one word (``train``,
``predict``, ``fly`` ...). The older hyphenated names (``simulate-serve``, ``label-eval`` ...)
and the group words without ``run`` (``uavpatrol label VIDEO``, ``uavpatrol patrol --world 3``)
are rewritten to these by :func:`canonical_argv`.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

import uavpatrol
import uavpatrol.cli
from uavpatrol.cli.extras import NEEDS_TRAINING, require_training_extra
from uavpatrol.errors import UserError

ALIASES = {
    "simulate-serve": ("simulate", "serve"),
    "label-eval": ("label", "eval"),
    "label-batch": ("label", "batch"),
    "label-import-patrol": ("label", "import-patrol"),
    "label-export-patrol": ("label", "export-patrol"),
    "patrol-bench": ("patrol", "bench"),
    "patrol-compare": ("patrol", "compare"),
}
"""Older command name -> the group and command it now is."""

DEFAULT_COMMAND = {"label": "run", "patrol": "run"}
"""Group -> the command meant when the next word is not one of the group's commands."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="uavpatrol",
        description="Teach a drone to patrol roads by watching a person walk them.",
        epilog="Older names still work: " + ", ".join(f"{old} = {' '.join(new)}" for old, new in ALIASES.items())
               + "; `uavpatrol label VIDEO ...` = `label run VIDEO ...`, `uavpatrol patrol --world ...` = "
                 "`patrol run --world ...`.",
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


def subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """Command name -> its parser, for a parser with subcommands (empty without)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def canonical_argv(parser: argparse.ArgumentParser, argv: list[str]) -> list[str]:
    """``argv`` in the current grammar: an older name replaced by its group and command,
    a group's default command inserted where the next word is none of the group's."""
    if argv and argv[0] in ALIASES:
        return [*ALIASES[argv[0]], *argv[1:]]
    if len(argv) >= 2 and argv[0] in DEFAULT_COMMAND and argv[1] not in ("-h", "--help"):
        group = subcommands(parser).get(argv[0])
        if group is not None and argv[1] not in subcommands(group):
            return [argv[0], DEFAULT_COMMAND[argv[0]], *argv[1:]]
    return list(argv)


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(canonical_argv(parser, sys.argv[1:] if argv is None else list(argv)))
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
