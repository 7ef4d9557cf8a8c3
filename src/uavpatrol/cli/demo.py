"""``uavpatrol demo``: the whole system on the built-in simulator, in one command."""

from __future__ import annotations

import sys
from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "demo", help="film, auto-label, train, evaluate, fly a patrol and open the ground station",
        description="From nothing to a flying patrol: simulated observation footage, auto-labels, a "
                    "fine-tuned UAVPatrolNet (--full: trained from scratch), Table I against the baselines, "
                    "a 1 km patrol with 3 instructions, and the ground station. Rerunning resumes.")
    p.add_argument("--out", type=Path, default=Path("runs/demo"), help="output folder (default runs/demo)")
    p.add_argument("--full", action="store_true", help="train from scratch instead of fine-tuning (slower)")
    p.add_argument("--frames", type=int, default=450, help="frames per recording (default 450)")
    p.add_argument("--no-station", action="store_true",
                   help="do not serve the ground station at the end (default: serve it when run in a terminal)")
    p.add_argument("--port", type=int, default=8765, help="ground station port (default 8765)")
    p.set_defaults(handler=run)


def run(args) -> int:
    from uavpatrol.workflow.demo import DemoConfig, run_demo

    station = not args.no_station and sys.stdin.isatty()
    run_demo(DemoConfig(out=args.out, mode="full" if args.full else "quick", frames=args.frames,
                        station=station, station_port=args.port))
    return 0
