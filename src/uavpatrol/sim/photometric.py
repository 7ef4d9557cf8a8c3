"""Camera photometric effects on rendered frames: exposure, overexposure, colour cast, motion blur,
sensor noise, compression artefacts.

Each effect's strength drifts slowly over time (a seeded random process), so a video
looks like one camera under changing light rather than independent noise per frame; the
same seed gives the same effects. All effects are cheap at 1920x1080: exposure and colour
cast are one lookup table, the noise comes from a bank generated once and shifted per
frame, blur and JPEG round trips happen only during short random episodes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from uavpatrol.sim.tracking_drone import OrnsteinUhlenbeck

NOISE_BANK_MARGIN_PX = 64
"""Extra rows and columns of the noise bank, the room for its per-frame shift."""
SMOOTHING_S = 1.0
"""Time constant [s] of the lag that smooths the random exposure and cast drifts (no flicker)."""


@dataclass(frozen=True)
class PhotometricConfig:
    """Strengths of the effects; ``enabled=False`` passes frames through untouched.

    Exposure is in stops (log2 of the gain), casts are relative per-channel gains, noise
    in grey levels (of 255), blur lengths in pixels at 1920 px width (scaled with the
    frame), chances are the fraction of time an episode is running.
    """

    enabled: bool = True
    exposure_sigma_stops: float = 0.25
    exposure_time_s: float = 6.0
    overexposure_chance: float = 0.05
    overexposure_stops: float = 1.2
    colour_cast_sigma: float = 0.05
    colour_cast_time_s: float = 20.0
    noise_sigma: float = 3.0
    blur_chance: float = 0.08
    blur_max_px: float = 9.0
    compression_chance: float = 0.05
    compression_quality: tuple[int, int] = (15, 45)
    episode_s: float = 1.5
    """Mean duration of an overexposure, blur or compression episode."""

    def __post_init__(self):
        chances = (self.overexposure_chance, self.blur_chance, self.compression_chance)
        if not all(0.0 <= c < 1.0 for c in chances):
            raise ValueError(f"episode chances must lie in [0, 1), got {chances}")
        if min(self.exposure_sigma_stops, self.overexposure_stops, self.colour_cast_sigma, self.noise_sigma,
               self.blur_max_px) < 0:
            raise ValueError("effect strengths must be >= 0")
        if min(self.exposure_time_s, self.colour_cast_time_s, self.episode_s) <= 0:
            raise ValueError("effect time constants must be positive")
        if not 1 <= self.compression_quality[0] <= self.compression_quality[1] <= 100:
            raise ValueError(f"JPEG qualities must satisfy 1 <= low <= high <= 100, got {self.compression_quality}")


class Episode:
    """An on/off random process: on for ``chance`` of the time, episodes ``mean_s`` long on average."""

    def __init__(self, chance: float, mean_s: float, rng: np.random.Generator):
        self._rng, self._chance, self._mean_s = rng, chance, mean_s
        self.on = bool(rng.random() < chance)

    def step(self, dt_s: float) -> bool:
        if self._chance <= 0.0:
            self.on = False
            return False
        end_rate = 1.0 / self._mean_s
        start_rate = end_rate * self._chance / (1.0 - self._chance)
        rate = end_rate if self.on else start_rate
        if self._rng.random() < 1.0 - math.exp(-rate * dt_s):
            self.on = not self.on
        return self.on


def motion_blur_kernel(length_px: float, angle_rad: float) -> np.ndarray:
    """A normalised line kernel of ``length_px`` along ``angle_rad`` (image axes)."""
    size = max(3, int(math.ceil(length_px)) | 1)
    kernel = np.zeros((size, size), np.float32)
    c = (size - 1) / 2.0
    dx, dy = 0.5 * length_px * math.cos(angle_rad), 0.5 * length_px * math.sin(angle_rad)
    shift = 4
    scale = 1 << shift
    cv2.line(kernel, (round((c - dx) * scale), round((c - dy) * scale)),
             (round((c + dx) * scale), round((c + dy) * scale)), 1.0, 1, cv2.LINE_AA, shift)
    return kernel / kernel.sum()


class Photometric:
    """Applies the effects to a stream of ``width_px`` x ``height_px`` BGR frames, in order."""

    def __init__(self, config: PhotometricConfig, rng: np.random.Generator, width_px: int, height_px: int):
        self.config, self._rng = config, rng
        self.width_px, self.height_px = width_px, height_px
        self._exposure = OrnsteinUhlenbeck(config.exposure_sigma_stops, config.exposure_time_s, rng)
        self._cast = OrnsteinUhlenbeck(config.colour_cast_sigma, config.colour_cast_time_s, rng, size=3)
        self._stops, self._cast_gains = float(self._exposure.value[0]), self._cast.value.copy()
        self._overexposed = Episode(config.overexposure_chance, config.episode_s, rng)
        self._blurred = Episode(config.blur_chance, config.episode_s, rng)
        self._compressed = Episode(config.compression_chance, config.episode_s, rng)
        self._levels = np.arange(256, dtype=np.float32)[:, None]
        self._noise_up = self._noise_down = None
        if config.enabled and config.noise_sigma > 0:
            shape = (height_px + NOISE_BANK_MARGIN_PX, width_px + NOISE_BANK_MARGIN_PX, 3)
            noise = rng.normal(0.0, config.noise_sigma, shape).astype(np.float32)
            self._noise_up = np.clip(noise + 0.5, 0, 255).astype(np.uint8)
            self._noise_down = np.clip(-noise + 0.5, 0, 255).astype(np.uint8)

    def lookup_table(self) -> np.ndarray:
        """The current exposure and colour-cast map, (1, 256, 3) uint8 (values clip: overexposure)."""
        stops = self._stops + (self.config.overexposure_stops if self._overexposed.on else 0.0)
        gains = (2.0 ** stops) * (1.0 + self._cast_gains)
        return np.clip(self._levels * gains[None, :].astype(np.float32) + 0.5, 0, 255).astype(np.uint8)[None]

    def apply(self, frame_bgr: np.ndarray, dt_s: float) -> np.ndarray:
        """The next frame of the stream with the effects (a new array; ``frame_bgr`` may be reused)."""
        cfg = self.config
        if not cfg.enabled:
            return frame_bgr
        if frame_bgr.shape != (self.height_px, self.width_px, 3):
            raise ValueError(f"frame shape {frame_bgr.shape} is not ({self.height_px}, {self.width_px}, 3)")
        follow = 1.0 - math.exp(-dt_s / SMOOTHING_S)
        self._stops += follow * (float(self._exposure.step(dt_s)[0]) - self._stops)
        self._cast_gains += follow * (self._cast.step(dt_s) - self._cast_gains)
        for episode in (self._overexposed, self._blurred, self._compressed):
            episode.step(dt_s)
        out = cv2.LUT(frame_bgr, self.lookup_table())
        if self._blurred.on and cfg.blur_max_px > 0:
            length = self._rng.uniform(0.3, 1.0) * cfg.blur_max_px * self.width_px / 1920.0
            if length >= 1.5:
                out = cv2.filter2D(out, -1, motion_blur_kernel(length, self._rng.uniform(0, math.pi)))
        if self._noise_up is not None:
            dy, dx = (int(v) for v in self._rng.integers(0, NOISE_BANK_MARGIN_PX, 2))
            rows, cols = slice(dy, dy + self.height_px), slice(dx, dx + self.width_px)
            cv2.add(out, self._noise_up[rows, cols], dst=out)
            cv2.subtract(out, self._noise_down[rows, cols], dst=out)
        if self._compressed.on:
            quality = int(self._rng.integers(cfg.compression_quality[0], cfg.compression_quality[1] + 1))
            _, data = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, quality])
            out = cv2.imdecode(data, cv2.IMREAD_COLOR)
        return out
