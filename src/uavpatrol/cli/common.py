"""Options every command spells the same way."""

from __future__ import annotations

import argparse


def add_quiet(parser) -> None:
    """``--quiet``: no progress bar (``args.quiet``); ``--no-progress``, its older name, still works."""
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--no-progress", dest="quiet", action="store_true", help=argparse.SUPPRESS)


def default_model():
    """The shipped model, what every command that needs a model uses when none is given;
    UserError saying how to make one if it is missing."""
    from uavpatrol.errors import UserError
    from uavpatrol.models.shipped import DEFAULT_MODEL

    if not DEFAULT_MODEL.is_file():
        raise UserError(f"no --model given and the shipped model {DEFAULT_MODEL} is missing; train one with "
                        "`uavpatrol train --data DIR ... --out RUN`, then pass --model RUN or export it with "
                        f"`uavpatrol export --model RUN --out {DEFAULT_MODEL}`")
    return DEFAULT_MODEL


def frame_size(text: str, option: str) -> tuple[int, int]:
    """``"640x360"`` -> ``(640, 360)`` [px]; UserError naming ``option`` for anything else."""
    from uavpatrol.errors import UserError

    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise UserError(f"{option} {text!r} is not WIDTHxHEIGHT in pixels, e.g. 640x360") from None
    if width < 16 or height < 16:
        raise UserError(f"{option} {text!r} is too small: at least 16x16 pixels")
    return width, height
