"""Inter-frame homographies of the ground plane: the camera motion between two frames.

Each estimator is fed the frames of a video in order (:meth:`add`) and returns, for each
new frame, the 3x3 homography mapping its pixels into the previous frame, estimated from
the background only (the navigator's box is masked out: it moves on its own).

* :class:`SiftMatcher` is the paper's method: SIFT on full-resolution frames, brute-force
  L2 matching without a ratio test, a match kept if its distance is below 0.6 x the
  largest distance, at least 100 such matches, outliers removed with a RANSAC
  fundamental matrix, then ``findHomography(RANSAC, 3.0)``. About 1.5 s per 1080p frame.
* :class:`FlowMatcher`, the default: corners tracked by pyramidal Lucas-Kanade optical
  flow between consecutive frames at reduced resolution (480 px wide by default, 1/4 of
  1080p: the ground moves
  a few pixels per frame, and hundreds of sub-pixel flow vectors at 480x270 fix the
  homography to a few hundredths of a full-resolution pixel), corners kept from frame to
  frame and re-detected when too few survive, RANSAC homography. Each frame is normalised
  to a fixed mean and contrast first, so exposure changes do not bias the flow. Corners
  are detected cell by cell of a grid, so that they cover the whole frame: over real
  aerial imagery the strongest corners crowd on roofs and trees to one side, and a
  homography fitted there misses by tenths of a pixel a frame at the navigator (on a
  WorldView-2 orthophoto with sensor noise: 8-frame drift 1.4 px at the 95th percentile
  with corners by strength alone, 0.6 px by a 4 x 4 grid).
  About 3 ms per 1080p frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from uavpatrol.geometry.homography import normalize_homography, reprojection_errors_px


@dataclass(frozen=True)
class PairHomography:
    """The homography of one consecutive pair (``matrix`` maps the later frame into the earlier),
    or ``matrix = None`` with a ``reason``. ``matches``: correspondences found; ``inliers``: those
    the homography explains; ``reprojection_px``: their median error [full-resolution px]."""

    matrix: np.ndarray | None
    matches: int
    inliers: int
    reprojection_px: float
    reason: str = ""


def scale_matrix(scale: float) -> np.ndarray:
    """Homography from full-resolution pixels to pixels of an image resized by ``scale``
    (pixel centres at integers: ``u_small = (u + 0.5) * scale - 0.5``)."""
    offset = 0.5 * scale - 0.5
    return np.array([[scale, 0.0, offset], [0.0, scale, offset], [0.0, 0.0, 1.0]])


def box_mask(shape, box, margin: float, scale: float = 1.0) -> np.ndarray:
    """uint8 mask of ``shape`` (255 = usable) with the box ``(x, y, w, h)`` [full-res px],
    grown by ``margin`` times its size on each side, blanked out."""
    mask = np.full(shape[:2], 255, np.uint8)
    if box is not None:
        x, y, w, h = box
        x0 = int(np.floor((x - margin * w) * scale))
        y0 = int(np.floor((y - margin * h) * scale))
        x1 = int(np.ceil((x + w + margin * w) * scale))
        y1 = int(np.ceil((y + h + margin * h) * scale))
        mask[max(0, y0):max(0, y1), max(0, x0):max(0, x1)] = 0
    return mask


def fit_homography(later_px, earlier_px, threshold_px: float, min_inliers: int):
    """RANSAC homography mapping ``later_px (N, 2)`` onto ``earlier_px (N, 2)``.

    Returns ``(matrix or None, inlier mask (N,) bool, median inlier error [px], reason)``.
    """
    count = len(later_px)
    if count < max(4, min_inliers):
        return None, np.zeros(count, bool), float("nan"), f"only {count} matches (need {max(4, min_inliers)})"
    matrix, mask = cv2.findHomography(later_px, earlier_px, cv2.RANSAC, threshold_px, maxIters=2000,
                                      confidence=0.995)
    if matrix is None or not np.all(np.isfinite(matrix)) or abs(matrix[2, 2]) < 1e-12:
        return None, np.zeros(count, bool), float("nan"), "no consistent homography"
    inliers = mask.ravel().astype(bool)
    if inliers.sum() < min_inliers:
        return None, inliers, float("nan"), f"only {int(inliers.sum())} inliers (need {min_inliers})"
    matrix = normalize_homography(matrix)
    error = float(np.median(reprojection_errors_px(matrix, later_px[inliers], earlier_px[inliers])))
    return matrix, inliers, error, ""


@dataclass(frozen=True)
class SiftConfig:
    """The paper's matching rules (see the module docstring)."""

    distance_ratio: float = 0.6
    min_matches: int = 100
    ransac_px: float = 3.0
    box_margin: float = 0.5

    def __post_init__(self):
        if not 0 < self.distance_ratio <= 1:
            raise ValueError(f"distance ratio must lie in (0, 1], got {self.distance_ratio}")
        if self.min_matches < 4:
            raise ValueError(f"a homography needs at least 4 matches, got {self.min_matches}")
        if not self.ransac_px > 0:
            raise ValueError(f"RANSAC threshold must be positive, got {self.ransac_px}")


class SiftMatcher:
    """The paper's full-resolution SIFT homography (grayscale frames)."""

    def __init__(self, config: SiftConfig = SiftConfig()):
        self.config = config
        self._sift = cv2.SIFT.create()
        self._matcher = cv2.BFMatcher(cv2.NORM_L2)
        self._previous = None

    def add(self, gray: np.ndarray, navigator_box=None) -> PairHomography | None:
        """Feed the next frame; ``None`` for the first, else its :class:`PairHomography`."""
        mask = box_mask(gray.shape, navigator_box, self.config.box_margin)
        keypoints, descriptors = self._sift.detectAndCompute(gray, mask)
        previous, self._previous = self._previous, (keypoints, descriptors)
        if previous is None:
            return None
        if descriptors is None or previous[1] is None or len(keypoints) < 4 or len(previous[0]) < 4:
            return PairHomography(None, 0, 0, float("nan"), "too few SIFT features (featureless image)")
        matches = self._matcher.match(previous[1], descriptors)
        largest = max((m.distance for m in matches), default=0.0)
        good = [m for m in matches if m.distance < self.config.distance_ratio * largest]
        if len(good) < self.config.min_matches:
            return PairHomography(None, len(good), 0, float("nan"),
                                  f"only {len(good)} good SIFT matches (need {self.config.min_matches})")
        earlier = np.float32([previous[0][m.queryIdx].pt for m in good])
        later = np.float32([keypoints[m.trainIdx].pt for m in good])
        _, fmask = cv2.findFundamentalMat(earlier, later, cv2.FM_RANSAC, self.config.ransac_px, 0.99)
        if fmask is not None:
            keep = fmask.ravel().astype(bool)
            earlier, later = earlier[keep], later[keep]
        matrix, inliers, error, reason = fit_homography(later, earlier, self.config.ransac_px, 4)
        return PairHomography(matrix, len(good), int(inliers.sum()), error, reason)


@dataclass(frozen=True)
class FlowConfig:
    """Optical-flow homography settings.

    ``width_px``: width of the resized frames the flow runs on (never enlarged); ``max_corners``: corners
    detected; ``min_corners``: re-detect when fewer survive; ``min_inliers``: fewest
    RANSAC inliers accepted; ``ransac_px``: RANSAC threshold [px at the reduced scale];
    ``box_margin``: navigator box growth (times its size) excluded from the corners;
    ``grid_cells``: corners are detected in each cell of a ``grid_cells x grid_cells`` grid,
    ``max_corners / grid_cells**2`` per cell, each cell against its own strongest corner (1: by
    strength over the whole frame).
    """

    width_px: int = 480
    max_corners: int = 300
    min_corners: int = 150
    min_inliers: int = 40
    ransac_px: float = 0.75
    box_margin: float = 1.0
    window_px: int = 11
    pyramid_levels: int = 2
    grid_cells: int = 4

    def __post_init__(self):
        if self.width_px < 64:
            raise ValueError(f"flow width must be at least 64 px, got {self.width_px}")
        if not 4 <= self.min_inliers <= self.min_corners <= self.max_corners:
            raise ValueError("need 4 <= min_inliers <= min_corners <= max_corners, got "
                             f"{self.min_inliers}, {self.min_corners}, {self.max_corners}")
        if not self.ransac_px > 0:
            raise ValueError(f"RANSAC threshold must be positive, got {self.ransac_px}")
        if not 1 <= self.grid_cells <= 8:
            raise ValueError(f"grid cells must lie in 1..8 per side, got {self.grid_cells}")


CORNER_BLOCK_PX = 5
"""Neighbourhood [px, reduced scale] of the corner strength of :class:`FlowMatcher`'s corners."""


def normalise_exposure(gray: np.ndarray, mean: float = 128.0, std: float = 48.0) -> np.ndarray:
    """The image with its mean and standard deviation set to fixed values (uint8)."""
    m, s = cv2.meanStdDev(gray)
    gain = std / max(float(s[0, 0]), 1.0)
    return cv2.convertScaleAbs(gray.astype(np.float32) * gain + (mean - gain * float(m[0, 0])))


def grid_corners(gray: np.ndarray, mask: np.ndarray, max_corners: int, cells: int) -> np.ndarray:
    """Shi-Tomasi corners ``(N, 1, 2)`` float32 [px] of ``gray`` where ``mask`` is non-zero,
    up to ``max_corners // cells**2`` in each cell of a ``cells x cells`` grid, each cell
    against its own strongest corner, at least 8 px apart within a cell."""
    per_cell = max(1, max_corners // (cells * cells))
    height, width = gray.shape[:2]
    found, pad = [], CORNER_BLOCK_PX
    for i in range(cells):
        for j in range(cells):
            y0, y1, x0, x1 = i * height // cells, (i + 1) * height // cells, j * width // cells, (j + 1) * width // cells
            # the cell with a border of real pixels around it, so that corner strengths match the whole frame's
            top, left = max(0, y0 - pad), max(0, x0 - pad)
            cell_mask = np.zeros((min(height, y1 + pad) - top, min(width, x1 + pad) - left), np.uint8)
            cell_mask[y0 - top:y1 - top, x0 - left:x1 - left] = mask[y0:y1, x0:x1]
            corners = cv2.goodFeaturesToTrack(gray[top:top + cell_mask.shape[0], left:left + cell_mask.shape[1]],
                                              per_cell, 0.01, 8, mask=cell_mask, blockSize=CORNER_BLOCK_PX)
            if corners is not None:
                found.append(corners + np.array([left, top], np.float32))
    return np.concatenate(found) if found else np.empty((0, 1, 2), np.float32)


class FlowMatcher:
    """Consecutive-frame homographies from sparse pyramidal optical flow (grayscale frames)."""

    def __init__(self, config: FlowConfig = FlowConfig()):
        self.config = config
        self.scale = None
        self._previous = None
        self._points = None
        self._lk = dict(winSize=(config.window_px, config.window_px), maxLevel=config.pyramid_levels,
                        criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 20, 0.01))

    def _small(self, gray):
        if self.scale is None:
            self.scale = min(1.0, self.config.width_px / gray.shape[1])
            self._to_small = scale_matrix(self.scale)
            self._from_small = np.linalg.inv(self._to_small)
        if self.scale == 1:
            return normalise_exposure(gray)
        size = (round(gray.shape[1] * self.scale), round(gray.shape[0] * self.scale))
        return normalise_exposure(cv2.resize(gray, size, interpolation=cv2.INTER_AREA))

    def _detect(self, small, navigator_box):
        mask = box_mask(small.shape, navigator_box, self.config.box_margin, self.scale)
        return grid_corners(small, mask, self.config.max_corners, self.config.grid_cells)

    def add(self, gray: np.ndarray, navigator_box=None) -> PairHomography | None:
        """Feed the next frame; ``None`` for the first, else its :class:`PairHomography`.
        ``navigator_box``: where the navigator is in the PREVIOUS frame (masked from corners)."""
        small = self._small(gray)
        previous, self._previous = self._previous, small
        if previous is None:
            self._points = self._detect(small, navigator_box)
            return None
        if self._points is None or len(self._points) < self.config.min_corners:
            self._points = self._detect(previous, navigator_box)
        if len(self._points) < self.config.min_inliers:
            found = len(self._points)
            self._points = self._detect(small, None)
            return PairHomography(None, found, 0, float("nan"),
                                  f"only {found} corners to track (featureless or dark image)")
        moved, status, _ = cv2.calcOpticalFlowPyrLK(previous, small, self._points, None, **self._lk)
        ok = status.ravel().astype(bool)
        earlier = self._points[ok].reshape(-1, 2)
        later = moved[ok].reshape(-1, 2)
        matrix, inliers, error, reason = fit_homography(later, earlier, self.config.ransac_px,
                                                        self.config.min_inliers)
        self._points = later[inliers].reshape(-1, 1, 2) if matrix is not None else None
        if matrix is None:
            return PairHomography(None, len(earlier), int(inliers.sum()), float("nan"), reason)
        full = normalize_homography(self._from_small @ matrix @ self._to_small)
        return PairHomography(full, len(earlier), int(inliers.sum()), error / self.scale)
