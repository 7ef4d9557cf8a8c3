"""Benchmarks behind ``uavpatrol bench NAME``.

Each submodule ``uavpatrol.bench.NAME`` defines ``add_arguments(parser)`` and
``run(args) -> BenchResult``. :func:`record` writes the result as one section of
``docs/benchmarks.md`` (replacing that benchmark's previous section), with the
command that produced it and the machine it ran on.
"""

from __future__ import annotations

import os
import platform
import re
import sys
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from uavpatrol.fileio import atomic_write_text


@dataclass
class BenchResult:
    """What one benchmark measured: a markdown table body plus headline numbers."""

    name: str
    title: str
    rows: list[tuple[str, str, str]]
    """(figure, measured value, target or baseline) triples."""
    notes: list[str] = field(default_factory=list)
    numbers: dict = field(default_factory=dict)


def machine_description() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            names = [ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")]
        if names:
            cpu = names[0]
    except OSError:
        pass
    mem_gib = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    return f"{os.cpu_count()} cores ({cpu}), {mem_gib:.0f} GiB, Python {platform.python_version()}"


def render_section(result: BenchResult, command: str) -> str:
    stamp = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    lines = [
        f"<!-- bench:{result.name} -->",
        f"## {result.title}",
        "",
        f"Command: `{command}`  ",
        f"Machine: {machine_description()}  ",
        f"Run: {stamp}",
        "",
        "| figure | measured | target / baseline |",
        "|---|---|---|",
    ]
    lines += [f"| {a} | {b} | {c} |" for a, b, c in result.rows]
    if result.notes:
        lines.append("")
        lines += [f"- {n}" for n in result.notes]
    lines += ["", f"<!-- /bench:{result.name} -->"]
    return "\n".join(lines)


def record(result: BenchResult, path="docs/benchmarks.md", command: str | None = None) -> Path:
    """Replace (or append) the benchmark's section in ``path``."""
    command = command or "uavpatrol " + " ".join(sys.argv[1:])
    path = Path(path)
    text = path.read_text() if path.exists() else "# Benchmarks\n\nEach section: the command, the machine, the figures.\n"
    section = render_section(result, command)
    pattern = re.compile(rf"<!-- bench:{re.escape(result.name)} -->.*?<!-- /bench:{re.escape(result.name)} -->", re.S)
    if pattern.search(text):
        text = pattern.sub(lambda _: section, text)
    else:
        text = text.rstrip("\n") + "\n\n" + section + "\n"
    return atomic_write_text(path, text)
