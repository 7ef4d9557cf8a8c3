"""Reading the simulator's ``truth.csv`` (I/O edge).

Columns (per frame): ``frame, navigator_x, navigator_y, box_x, box_y, box_w, box_h`` [px],
``direction, translation`` (the exact labels of the pair frame -> frame+1; empty on the
last frame), ``road_width_frac`` and ``h00..h22`` (the homography mapping frame+1 into
frame). Any other per-frame CSV with a ``frame`` column can be read the same way.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from uavpatrol.errors import UserError
from uavpatrol.labeling.writer import read_table


def _number(text: str) -> float:
    try:
        return float(text) if text not in ("", None) else math.nan
    except ValueError:
        return math.nan


def read_columns(path, required=("frame",)) -> dict[str, np.ndarray]:
    """Every column of a CSV as a float array (empty cells = NaN), rows sorted by ``frame``.

    Raises UserError when the file is missing, empty or lacks a ``required`` column.
    """
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path} does not exist; give the truth.csv written by `uavpatrol simulate observe`")
    rows = read_table(path)
    if not rows:
        raise UserError(f"{path} has no rows; give a CSV with one row per frame")
    missing = [c for c in required if c not in rows[0]]
    if missing:
        raise UserError(f"{path} lacks column(s) {', '.join(missing)}; give a truth.csv with them")
    columns = {name: np.array([_number(r.get(name, "")) for r in rows]) for name in rows[0]}
    order = np.argsort(columns["frame"], kind="stable")
    return {name: values[order] for name, values in columns.items()}


def first_box(path, frame: int = 0) -> tuple[float, float, float, float]:
    """The navigator box ``(x, y, w, h)`` [px] of a truth.csv's row for ``frame`` (default: frame 0)."""
    columns = read_columns(path, ("frame", "box_x", "box_y", "box_w", "box_h"))
    rows = [i for i, f in enumerate(columns["frame"]) if int(f) == frame]
    if not rows:
        raise UserError(f"{path} has no row for frame {frame}; give --box X,Y,W,H instead")
    box = tuple(float(columns[c][rows[0]]) for c in ("box_x", "box_y", "box_w", "box_h"))
    if not all(math.isfinite(v) for v in box):
        raise UserError(f"the row of frame {frame} in {path} has no complete box; give --box X,Y,W,H instead")
    return box


def road_widths(path) -> dict[int, float]:
    """``frame -> road_width_frac`` for the rows of a CSV that have one."""
    columns = read_columns(path, ("frame", "road_width_frac"))
    return {int(f): float(w) for f, w in zip(columns["frame"], columns["road_width_frac"]) if math.isfinite(w)}
