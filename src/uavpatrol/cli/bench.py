"""``uavpatrol bench [NAME ...]``: run benchmarks and record them in docs/benchmarks.md."""

from __future__ import annotations

import argparse
import importlib
import pkgutil

import uavpatrol.bench
from uavpatrol.bench import record
from uavpatrol.errors import UserError


def available() -> list[str]:
    return sorted(m.name for m in pkgutil.iter_modules(uavpatrol.bench.__path__) if not m.name.startswith("_"))


def register(subparsers) -> None:
    parser = subparsers.add_parser("bench", help="run benchmarks, write docs/benchmarks.md")
    parser.add_argument("names", nargs="*", help=f"benchmarks to run (default: all of {', '.join(available())})")
    parser.add_argument("--doc", default="docs/benchmarks.md", help="markdown file to update")
    parser.add_argument("--no-record", action="store_true", help="print only, do not update --doc")
    for name in available():
        module = importlib.import_module(f"uavpatrol.bench.{name}")
        group = parser.add_argument_group(name)
        module.add_arguments(group)
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    names = args.names or available()
    unknown = [n for n in names if n not in available()]
    if unknown:
        raise UserError(f"unknown benchmark(s) {', '.join(unknown)}; choose from {', '.join(available())}")
    for name in names:
        module = importlib.import_module(f"uavpatrol.bench.{name}")
        print(f"== bench {name}", flush=True)
        result = module.run(args)
        for figure, measured, target in result.rows:
            print(f"  {figure}: {measured}   ({target})")
        if not args.no_record:
            path = record(result, args.doc, command=f"uavpatrol bench {name}")
            print(f"  recorded in {path}")
    return 0
