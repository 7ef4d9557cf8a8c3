"""Tiny synthetic labeled recordings: straight roads drawn on grass, with exact labels.

For tests and benchmarks of the training pipeline only (not a simulator): each frame is
a 400x100 view with one road of known direction and bottom-row offset, written in the
labeled-folder layout of :mod:`uavpatrol.data.dataset`.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import cv2
import numpy as np

from uavpatrol.geometry.conventions import angle_from_direction, column_from_translation
from uavpatrol.geometry.view import NETWORK_INPUT_HEIGHT_PX as H
from uavpatrol.geometry.view import NETWORK_INPUT_WIDTH_PX as W


def draw_road(direction: float, translation: float, width_px: int, rng: np.random.Generator) -> np.ndarray:
    """A (100, 400, 3) uint8 BGR view: grass, and a road leaving the bottom row at the
    column of ``translation`` heading ``direction`` (geometry.conventions)."""
    grass = np.array([40, 110, 50], np.float32) + rng.normal(0, 12, (H, W, 3)).astype(np.float32)
    view = np.clip(grass, 0, 255).astype(np.uint8)
    u0, v0 = float(column_from_translation(translation, W)), H - 1.0
    angle = float(angle_from_direction(direction))
    length = 4.0 * W
    u1, v1 = u0 - length * math.sin(angle), v0 - length * math.cos(angle)
    cv2.line(view, (round(u0), round(v0 + width_px)), (round(u1), round(v1)), (150, 150, 150), width_px,
             cv2.LINE_AA)
    return view


def write_recording(folder, frames: int, seed: int, direction_labeled: float = 0.8) -> Path:
    """Write ``frames`` views + labels.csv to ``folder``; a share ``1 - direction_labeled``
    of frames gets no direction label (translation only)."""
    folder = Path(folder)
    (folder / "views").mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(frames):
        direction = float(rng.uniform(-0.6, 0.6))
        translation = float(rng.uniform(-0.5, 0.5))
        width = int(rng.integers(12, 40))
        name = f"views/{i:06d}.png"
        cv2.imwrite(str(folder / name), draw_road(direction, translation, width, rng))
        labeled = rng.random() < direction_labeled
        rows.append({"frame": i, "image": name, "direction": f"{direction:.6f}" if labeled else "",
                     "translation": f"{translation:.6f}", "road_width_frac": f"{width / W:.4f}", "quality": "1"})
    with open(folder / "labels.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return folder
