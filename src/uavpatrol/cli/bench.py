"""``uavpatrol bench [NAME ...]``: run benchmarks; results go to runs/bench/benchmarks.md, or with
``--record`` into the tracked docs/benchmarks.md."""

from __future__ import annotations

import argparse
import importlib
import pkgutil

import uavpatrol.bench
from uavpatrol.bench import record
from uavpatrol.cli.extras import require_training_extra
from uavpatrol.errors import UserError

DEFAULT_OUT = "runs/bench/benchmarks.md"
RECORD_DOC = "docs/benchmarks.md"
NEEDS_TRAINING = {"control": ("torch", "onnx"), "infer": ("torch", "onnx"), "train": ("torch",)}
"""Benchmarks that time or export PyTorch models -> the modules of the training extra they import."""


def available() -> list[str]:
    return sorted(m.name for m in pkgutil.iter_modules(uavpatrol.bench.__path__) if not m.name.startswith("_"))


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "bench", help=f"run benchmarks, write {DEFAULT_OUT} (--record: {RECORD_DOC})",
        description=f"Run the named benchmarks (default: all) and write each one's section of figures into "
                    f"--out ({DEFAULT_OUT}); --record writes them into the tracked {RECORD_DOC} instead. "
                    f"{', '.join(NEEDS_TRAINING)} need the training extra.")
    parser.add_argument("names", nargs="*", help=f"benchmarks to run (default: all of {', '.join(available())})")
    parser.add_argument("--out", default=DEFAULT_OUT, metavar="FILE.md",
                        help=f"markdown file the sections go to without --record (default {DEFAULT_OUT})")
    parser.add_argument("--record", nargs="?", const=RECORD_DOC, default=None, metavar="DOC",
                        help=f"record the sections into this markdown doc instead (bare --record: {RECORD_DOC})")
    parser.add_argument("--doc", dest="record", help=argparse.SUPPRESS)
    parser.add_argument("--no-record", action="store_true", help="print only, write no file")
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
        if name in NEEDS_TRAINING:
            require_training_extra(f"uavpatrol bench {name}", NEEDS_TRAINING[name])
    target = args.record or args.out
    for name in names:
        module = importlib.import_module(f"uavpatrol.bench.{name}")
        print(f"== bench {name}", flush=True)
        result = module.run(args)
        for figure, measured, target_text in result.rows:
            print(f"  {figure}: {measured}   ({target_text})")
        if not args.no_record:
            path = record(result, target, command=f"uavpatrol bench {name}")
            print(f"  recorded in {path}")
    return 0

