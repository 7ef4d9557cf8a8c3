"""The controller file of a patrol, a flight or a replay (``--controller FILE``): a JSON
object of :class:`uavpatrol.control.config.ControllerConfig` keys to change, e.g.
``{"turn_hold_s": 6, "turn_hold_translation_weight": 1}``. Reads the file; every error a
user can make (no file, not JSON, not an object, an unknown key, a value out of range)
is a UserError naming the file."""

from __future__ import annotations

import json
from pathlib import Path

from uavpatrol.control.config import ControllerConfig
from uavpatrol.errors import UserError

EXAMPLE = '{"turn_hold_s": 6, "turn_hold_translation_weight": 1}'


def controller_overrides(path) -> dict:
    """The JSON object in ``path``; UserError naming the file otherwise."""
    try:
        values = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UserError(f"cannot read controller file {path}: {exc}") from exc
    if not isinstance(values, dict):
        raise UserError(f"controller file {path}: expected a JSON object of controller keys, e.g. {EXAMPLE}")
    return values


def load_controller_config(path, base: dict | None = None) -> ControllerConfig:
    """``base`` (a config's ``to_dict()``; the defaults when None) with the keys in ``path`` changed."""
    start = ControllerConfig().to_dict() if base is None else base
    try:
        return ControllerConfig.from_dict({**start, **controller_overrides(path)})
    except (ValueError, TypeError) as exc:
        raise UserError(f"controller file {path}: {exc}") from exc
