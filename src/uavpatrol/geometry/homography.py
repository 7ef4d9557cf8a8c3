"""Planar homographies: apply, normalise, compare. Pure numpy."""

from __future__ import annotations

import numpy as np


def normalize_homography(matrix) -> np.ndarray:
    """Scale a 3x3 homography so that its bottom-right entry is 1.

    Raises ValueError for a matrix that is not 3x3, not finite or has ``h22 == 0``.
    """
    h = np.asarray(matrix, dtype=float)
    if h.shape != (3, 3) or not np.all(np.isfinite(h)):
        raise ValueError(f"a homography is a finite 3x3 matrix, got shape {h.shape}")
    if abs(h[2, 2]) < 1e-15:
        raise ValueError("homography has h22 = 0 and cannot be normalised")
    return h / h[2, 2]


def apply_homography(matrix, points) -> np.ndarray:
    """Map points ``(N, 2)`` (or one point ``(2,)``) through a 3x3 homography."""
    pts = np.asarray(points, dtype=float)
    single = pts.ndim == 1
    pts = np.atleast_2d(pts)
    h = np.asarray(matrix, dtype=float)
    homogeneous = pts @ h[:, :2].T + h[:, 2]
    mapped = homogeneous[:, :2] / homogeneous[:, 2:3]
    return mapped[0] if single else mapped


def reprojection_errors_px(matrix, source_points, target_points) -> np.ndarray:
    """Distances [px] between ``H @ source`` and ``target`` for each point pair."""
    return np.linalg.norm(apply_homography(matrix, source_points) - np.asarray(target_points, float), axis=1)


def grid_points(width_px: int, height_px: int, count: int = 5) -> np.ndarray:
    """A ``count x count`` grid of pixel positions covering an image, ``(count**2, 2)``."""
    us = np.linspace(0, width_px - 1, count)
    vs = np.linspace(0, height_px - 1, count)
    return np.array([(u, v) for v in vs for u in us])


def homography_distance_px(a, b, width_px: int, height_px: int) -> float:
    """Largest displacement [px] between two homographies over a grid of the image."""
    grid = grid_points(width_px, height_px)
    return float(np.max(np.linalg.norm(apply_homography(a, grid) - apply_homography(b, grid), axis=1)))
