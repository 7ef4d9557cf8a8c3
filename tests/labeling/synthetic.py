"""Synthetic observation footage with exact answers, for the labelling tests.

A textured ground image is seen by a moving, turning camera (frame -> ground similarity
``G_k``); a navigator (a checkerboard disc on a dark body) walks a known path on the
ground. Frames are rendered with sub-pixel accuracy, so the exact homographies and
centres are known: ``H_{k-1<-k} = G_{k-1}^-1 G_k`` and ``c_k = G_k^-1 n_k``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from uavpatrol.geometry import conventions
from uavpatrol.geometry.homography import apply_homography
from uavpatrol.geometry.view import view_ahead_of_navigator
from uavpatrol.sim.photometric import motion_blur_kernel
from uavpatrol.video import VideoWriter


def ground_texture(size_px: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    coarse = cv2.resize(rng.integers(0, 255, (size_px // 16, size_px // 16, 3), dtype=np.uint8),
                        (size_px, size_px), interpolation=cv2.INTER_CUBIC)
    fine = cv2.GaussianBlur(rng.integers(0, 255, (size_px, size_px, 3), dtype=np.uint8), (0, 0), 1.2)
    return cv2.addWeighted(coarse, 0.55, fine, 0.45, 0)


def navigator_sprite(size_px: int) -> tuple[np.ndarray, np.ndarray]:
    """A checkerboard square on a dark ring (BGR) and its alpha mask, ``size_px`` square."""
    sprite = np.full((size_px, size_px, 3), (40, 30, 160), np.uint8)
    cells = 4
    inner = size_px * 3 // 4
    offset = (size_px - inner) // 2
    for r in range(cells):
        for c in range(cells):
            colour = 245 if (r + c) % 2 == 0 else 15
            y0, y1 = offset + r * inner // cells, offset + (r + 1) * inner // cells
            x0, x1 = offset + c * inner // cells, offset + (c + 1) * inner // cells
            sprite[y0:y1, x0:x1] = colour
    alpha = np.zeros((size_px, size_px), np.float32)
    cv2.circle(alpha, (size_px // 2, size_px // 2), size_px // 2, 1.0, -1, cv2.LINE_AA)
    return sprite, alpha


@dataclass
class Footage:
    """Rendered frames plus exact truth."""

    frames: list[np.ndarray]
    centres: np.ndarray            # (N, 2) navigator centre per frame [px]
    into_previous: list[np.ndarray]  # H mapping frame k into k-1 (index 0: identity)
    box_size_px: int
    width_px: int
    height_px: int
    ground_from_frame: list[np.ndarray] = field(default_factory=list)

    def box(self, k: int = 0):
        half = self.box_size_px / 2
        u, v = self.centres[k]
        return (u - half, v - half, self.box_size_px, self.box_size_px)

    def true_label(self, i: int, j: int):
        """(direction, translation) of the exact pair i -> j in the conventions."""
        to_i = np.linalg.inv(self.ground_from_frame[i]) @ self.ground_from_frame[j]
        c, c2 = self.centres[i], apply_homography(to_i, self.centres[j])
        d = float(conventions.direction_from_displacement(*(c2 - c)))
        row = view_ahead_of_navigator(self.width_px, self.height_px, c[1], self.box_size_px).bottom_row
        return d, conventions.translation_label(tuple(c), tuple(c2), row, self.width_px)

    def write(self, path, fps: float = 30.0):
        with VideoWriter(path, self.width_px, self.height_px, fps, crf=16) as writer:
            for frame in self.frames:
                writer.write(frame)
        return path


def render(frames: int = 60, width_px: int = 640, height_px: int = 360, walk_heading_deg: float = 20.0,
           speed_px: float = 1.2, camera_turn_deg: float = 0.15, camera_drift_px=(0.8, -0.5),
           box_size_px: int = 15, seed: int = 0, exposure_swing: float = 0.0,
           black_frames: tuple[int, int] | None = None, navigator_start=None, navigator_turn_deg: float = 0.0,
           blur_from: tuple[int, float, float] | None = None) -> Footage:
    """Footage of a navigator walking straight at ``walk_heading_deg`` (left of image-up in
    the first frame) at ``speed_px`` ground px per frame, seen by a camera that drifts and
    turns. ``exposure_swing``: relative brightness change, sinusoidal over the clip;
    ``black_frames``: ``(first, last)`` frames rendered black; ``navigator_turn_deg``: the
    navigator turns on the spot by this much each frame (counter-clockwise in the image),
    still walking at ``walk_heading_deg``; ``blur_from``: ``(first frame, length [px],
    angle [deg])`` of a motion blur on every frame from the first on."""
    texture = ground_texture(max(width_px, height_px) * 2 + 200, seed)
    sprite, alpha = navigator_sprite(box_size_px)
    start = np.array(navigator_start if navigator_start is not None else (width_px / 2, height_px * 0.75))
    heading = math.radians(walk_heading_deg)
    step = np.array([-math.sin(heading), -math.cos(heading)]) * speed_px
    origin = np.array([texture.shape[1] / 2 - width_px / 2, texture.shape[0] / 2 - height_px / 2])
    out = Footage([], np.zeros((frames, 2)), [np.eye(3)], box_size_px, width_px, height_px)
    for k in range(frames):
        angle = math.radians(camera_turn_deg * k)
        c, s = math.cos(angle), math.sin(angle)
        centre = np.array([width_px / 2, height_px / 2])
        rot = np.array([[c, -s], [s, c]])
        shift = origin + centre + np.array(camera_drift_px) * k - rot @ centre
        ground_from_frame = np.array([[c, -s, shift[0]], [s, c, shift[1]], [0, 0, 1.0]])
        frame = cv2.warpPerspective(texture, ground_from_frame, (width_px, height_px),
                                    flags=cv2.WARP_INVERSE_MAP | cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT)
        ground_centre = origin + start + step * k
        navigator = apply_homography(np.linalg.inv(ground_from_frame), ground_centre)
        # Sprite: rotated with the camera (the navigator keeps its ground heading).
        half = (box_size_px - 1) / 2
        affine = cv2.getRotationMatrix2D((half, half), math.degrees(angle) + navigator_turn_deg * k, 1.0)
        affine[:, 2] += navigator - half
        layer = cv2.warpAffine(sprite, affine, (width_px, height_px), flags=cv2.INTER_LINEAR)
        mask = cv2.warpAffine(alpha, affine, (width_px, height_px), flags=cv2.INTER_LINEAR)[..., None]
        frame = (frame * (1 - mask) + layer * mask)
        if exposure_swing:
            frame = frame * (1 + exposure_swing * math.sin(2 * math.pi * k / frames))
        frame = np.clip(frame, 0, 255).astype(np.uint8)
        if blur_from and k >= blur_from[0]:
            frame = cv2.filter2D(frame, -1, motion_blur_kernel(blur_from[1], math.radians(blur_from[2])))
        if black_frames and black_frames[0] <= k <= black_frames[1]:
            frame[:] = 0
        out.frames.append(frame)
        out.centres[k] = navigator
        out.ground_from_frame.append(ground_from_frame)
        if k:
            out.into_previous.append(np.linalg.inv(out.ground_from_frame[k - 1]) @ ground_from_frame)
    return out
