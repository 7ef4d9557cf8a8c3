"""Field checks shared by the wire codecs. Pure.

Each function reads one field of a decoded JSON object and raises
:class:`~uavpatrol.link.framing.FramingError` naming the field when it is missing, of the
wrong type, not finite or out of range, so that no wire value reaches the runtime unchecked.
"""

from __future__ import annotations

import math

from uavpatrol.link.framing import FramingError


def number(d: dict, key: str, lo: float = -math.inf, hi: float = math.inf, where: str = "") -> float:
    """``d[key]`` as a finite float in ``[lo, hi]`` (JSON booleans are not numbers)."""
    if key not in d:
        raise FramingError(f"{where}{key} is missing")
    value = d[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise FramingError(f"{where}{key} must be a number, got {type(value).__name__}")
    value = float(value)
    if not math.isfinite(value):
        raise FramingError(f"{where}{key} must be finite")
    if not lo <= value <= hi:
        raise FramingError(f"{where}{key} = {value} outside [{lo}, {hi}]")
    return value


def optional_number(d: dict, key: str, lo: float = -math.inf, hi: float = math.inf,
                    where: str = "", default: float | None = None) -> float | None:
    """Like :func:`number`, but a missing or null field gives ``default``."""
    if d.get(key) is None:
        return default
    return number(d, key, lo, hi, where)


def integer(d: dict, key: str, lo: int, hi: int, where: str = "") -> int:
    """``d[key]`` as an int in ``[lo, hi]``; a float with an integral value is accepted."""
    value = number(d, key, lo, hi, where)
    if not float(value).is_integer():
        raise FramingError(f"{where}{key} must be a whole number, got {value}")
    return int(value)


def text(d: dict, key: str, choices: tuple[str, ...] | None = None, max_len: int = 256,
         where: str = "") -> str:
    """``d[key]`` as a string of at most ``max_len`` characters (one of ``choices``)."""
    if key not in d:
        raise FramingError(f"{where}{key} is missing")
    value = d[key]
    if not isinstance(value, str) or len(value) > max_len:
        raise FramingError(f"{where}{key} must be a string of at most {max_len} characters")
    if choices is not None and value not in choices:
        raise FramingError(f"{where}{key} = {value!r} not one of {', '.join(choices)}")
    return value


def only_keys(d: dict, allowed: set[str], where: str = "") -> None:
    """FramingError when ``d`` holds a key outside ``allowed``."""
    unknown = set(d) - allowed
    if unknown:
        raise FramingError(f"{where}unknown field(s) {', '.join(sorted(map(str, unknown)))}")
