"""``uavpatrol replay``: a flight log through a fresh pilot; same commands, or what differs."""

from __future__ import annotations

import argparse

from uavpatrol.errors import UserError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "replay", help="replay a flight log through the pilot and list commands that differ",
        description="Rebuild the pilot (controller + watchdog) from a `uavpatrol fly` log and feed it, tick by "
                    "tick, what the live pilot saw. Without --controller the commands must come out the same "
                    "(exit 0; exit 1 lists the first that differ). With --controller FILE (a JSON object of "
                    "controller keys, e.g. {\"yaw_gain_per_s\": 0.8}, over the log's own) it shows what that "
                    "controller would have commanded instead.")
    p.add_argument("log", metavar="LOG.jsonl", help="flight log written by `uavpatrol fly --log`")
    p.add_argument("--controller", metavar="FILE", help="JSON object of controller constants to change")
    p.add_argument("--show", type=int, default=10, help="how many differing commands to list (default 10)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from uavpatrol.cli.controller_file import load_controller_config
    from uavpatrol.runtime.flightlog import read_flight_log
    from uavpatrol.runtime.replay import replay_messages

    if args.show < 0:
        raise UserError(f"--show must be >= 0, got {args.show}")
    header, messages = read_flight_log(args.log)
    controller = load_controller_config(args.controller, header["controller"]) if args.controller else None
    result = replay_messages(header, messages, controller)
    if result.identical:
        print(f"{result.commands} commands replayed: identical to the log")
        return 0
    print(f"{result.commands} commands replayed: {len(result.diffs)} differ "
          f"({'changed controller' if controller else 'the pilot no longer gives what was flown'})")
    print("   time_s  logged forward/right [m/s] yaw [rad/s] source  ->  replayed")
    for d in result.diffs[:args.show]:
        a, b = d.logged, d.replayed
        print(f"{d.time_s:9.2f}  {a.forward_mps:6.2f} {a.right_mps:6.2f} {a.yaw_rate_rps:+6.3f} {a.source:<7}"
              f" ->  {b.forward_mps:6.2f} {b.right_mps:6.2f} {b.yaw_rate_rps:+6.3f} {b.source}")
    if len(result.diffs) > args.show:
        print(f"... and {len(result.diffs) - args.show} more")
    return 0 if controller else 1
