"""Observation footage: a tracking drone films the navigator walking the roads.

:func:`footage` yields the frames and their exact truth; :func:`write_observation`
writes them as ``video.mp4`` (H.264), ``truth.csv`` (one row per frame, formatted
deterministically) and ``meta.json`` into an output folder that appears only once
complete. Rendering runs in the calling thread, encoding in a second one (PyAV
releases the GIL while x264 works). The same world, configuration and seed give a
byte-identical truth.csv and meta.json and identical decoded frames.
"""

from __future__ import annotations

import dataclasses
import math
import queue
import sys
import threading
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

import uavpatrol
from uavpatrol.fileio import atomic_output_dir, atomic_write_json, atomic_write_text
from uavpatrol.geometry.camera import CameraIntrinsics
from uavpatrol.sim.looks import Look, LookConfig
from uavpatrol.sim.navigator import LEAD_TARGETS, Navigator, NavigatorConfig, legs_from_nodes
from uavpatrol.sim.photometric import Photometric, PhotometricConfig, motion_blur_kernel
from uavpatrol.sim.render import render_frame
from uavpatrol.sim.tracking_drone import TrackerConfig, TrackingDrone
from uavpatrol.sim.truth import FrameTruth, frame_truth
from uavpatrol.video import VideoWriter

HOMOGRAPHY_COLUMNS = [f"h{r}{c}" for r in range(3) for c in range(3)]
TRUTH_COLUMNS = [
    "frame", "time_s", "navigator_x", "navigator_y", "box_x", "box_y", "box_w", "box_h",
    "direction", "translation", "road_width_frac", *HOMOGRAPHY_COLUMNS,
    "navigator_x_m", "navigator_y_m", "walk_heading_rad", "drone_x_m", "drone_y_m", "altitude_m",
    "drone_yaw_rad", "road_heading_rad", "road_offset_m",
]
"""truth.csv's columns. Pixels for navigator_*/box_*, metres for *_m, radians for *_rad."""


FAULT_KINDS = ("blur", "exit")
EXIT_RAMP_S = 0.25
"""Time [s] the camera takes to swing away from the navigator, and back, in an exit fault."""


@dataclass(frozen=True)
class FootageFault:
    """A stretch of footage from ``start_s`` for ``duration_s`` [s] where filming goes wrong:
    ``"blur"``: every frame motion-blurred by ``strength`` px (at 1920 px width) at 45 deg;
    ``"exit"``: the camera swings ``strength`` frame widths to its right (in
    :data:`EXIT_RAMP_S`), so that the navigator leaves the frame, and back. The truth stays
    exact (it is computed from the swung camera)."""

    kind: str
    start_s: float
    duration_s: float
    strength: float

    def __post_init__(self):
        if self.kind not in FAULT_KINDS:
            raise ValueError(f"fault kind must be one of {FAULT_KINDS}, got {self.kind!r}")
        if not (self.start_s >= 0 and self.duration_s > 0 and self.strength > 0):
            raise ValueError("a fault needs start_s >= 0, duration_s > 0 and strength > 0")

    def weight(self, time_s: float) -> float:
        """How far the fault is on at ``time_s``: 0..1 (an exit ramps, a blur switches)."""
        into, left = time_s - self.start_s, self.start_s + self.duration_s - time_s
        if into < 0 or left < 0:
            return 0.0
        if self.kind == "blur":
            return 1.0
        return float(min(1.0, into / EXIT_RAMP_S, left / EXIT_RAMP_S))


def _swung(pose, fault: FootageFault, time_s: float, ground_width_m: float):
    shift = fault.weight(time_s) * fault.strength * ground_width_m
    return dataclasses.replace(pose, x_m=pose.x_m + shift * math.sin(pose.yaw_rad),
                               y_m=pose.y_m - shift * math.cos(pose.yaw_rad))


@dataclass(frozen=True)
class ObservationConfig:
    """What to film and how. ``seed`` drives the walk, the tracker and the camera effects."""

    frames: int
    seed: int = 0
    fps: float = 30.0
    width_px: int = 1920
    height_px: int = 1080
    hfov_deg: float = 70.0
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    navigator: NavigatorConfig = field(default_factory=NavigatorConfig)
    photometric: PhotometricConfig = field(default_factory=PhotometricConfig)
    look: LookConfig | None = None
    """Domain randomisation of the recording's look (:mod:`uavpatrol.sim.looks`), drawn once; None: none."""
    route: tuple[int, ...] = ()
    """Node ids the navigator walks first (random turns after them)."""
    junction_lead_m: tuple[float, float] | None = None
    """Without a route: start U(a, b) m before a junction or bend (see :class:`Navigator`)."""
    lead_into: str = "junction"
    """What ``junction_lead_m`` walks into: "junction" or "bend" (:data:`LEAD_TARGETS`)."""
    crf: int = 20
    preset: str = "superfast"
    """x264 preset: superfast costs ~40 % less CPU than veryfast for ~10 % larger files."""
    encoder_threads: int = 2
    """A fixed x264 thread count keeps the encoded video reproducible."""
    faults: tuple[FootageFault, ...] = ()
    """Stretches of blurred footage or of the navigator out of view (:class:`FootageFault`)."""

    def __post_init__(self):
        if self.frames <= 0:
            raise ValueError(f"the number of frames must be positive, got {self.frames}")
        if not 0.0 < self.fps <= 240.0:
            raise ValueError(f"fps must lie in (0, 240], got {self.fps}")
        if self.width_px < 16 or self.height_px < 16 or self.width_px % 2 or self.height_px % 2:
            raise ValueError(f"the frame size must be even and at least 16x16 (H.264, 4:2:0), "
                             f"got {self.width_px}x{self.height_px}")
        if self.encoder_threads < 1:
            raise ValueError(f"encoder_threads must be >= 1, got {self.encoder_threads}")
        if self.lead_into not in LEAD_TARGETS:
            raise ValueError(f"lead_into must be one of {LEAD_TARGETS}, got {self.lead_into!r}")
        CameraIntrinsics.from_hfov(self.width_px, self.height_px, self.hfov_deg)

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return CameraIntrinsics.from_hfov(self.width_px, self.height_px, self.hfov_deg)


def footage(world, config: ObservationConfig) -> Iterator[tuple[np.ndarray, FrameTruth]]:
    """Yield ``(frame_bgr (H, W, 3) uint8, truth)`` for each frame. The walk, the flight, the
    camera effects and the look draw on separate random streams: switching effects or the look
    off changes only the pixels."""
    intrinsics, dt = config.intrinsics, 1.0 / config.fps
    walk_rng, tracker_rng, camera_rng, look_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(config.seed).spawn(4))
    navigator = Navigator(world.roads, config.navigator, walk_rng, route=config.route,
                          junction_lead_m=config.junction_lead_m, lead_into=config.lead_into)
    drone = TrackingDrone(intrinsics, config.tracker, tracker_rng, navigator.state)
    effects = None
    if config.photometric.enabled:
        effects = Photometric(config.photometric, camera_rng, intrinsics.width_px, intrinsics.height_px)
    ground_width_m = 2.0 * config.tracker.altitude_m * math.tan(math.radians(config.hfov_deg) / 2.0)

    def filmed(pose, index):
        for fault in config.faults:
            if fault.kind == "exit":
                pose = _swung(pose, fault, index * dt, ground_width_m)
        return pose

    look = None if config.look is None else Look(config.look, look_rng, intrinsics.width_px, intrinsics.height_px,
                                                  navigator.state.position_m, world.roads)
    pose, walker = drone.pose, navigator.state
    for index in range(config.frames):
        if index + 1 < config.frames:
            next_walker = navigator.step(dt)
            next_pose = drone.step(next_walker, dt)
            truth = frame_truth(intrinsics, world.roads, index, index * dt, filmed(pose, index), walker,
                                filmed(next_pose, index + 1), next_walker)
        else:
            next_pose = next_walker = None
            truth = frame_truth(intrinsics, world.roads, index, index * dt, filmed(pose, index), walker)
        frame = render_frame(world, intrinsics, filmed(pose, index), walker, effects, dt, look)
        for fault in config.faults:
            if fault.kind == "blur" and fault.weight(index * dt):
                frame = cv2.filter2D(frame, -1, motion_blur_kernel(fault.strength * config.width_px / 1920.0,
                                                                   math.pi / 4))
        yield frame, truth
        pose, walker = next_pose, next_walker


def _fmt(value: float, decimals: int) -> str:
    text = f"{value:.{decimals}f}"
    return text[1:] if text.startswith("-") and not text.strip("-0.") else text


def truth_row(truth: FrameTruth) -> list[str]:
    """One truth.csv row (see :data:`TRUTH_COLUMNS`); pair cells empty on the last frame."""
    box, nav, pose, road = truth.box, truth.navigator, truth.pose, truth.road
    pair = ["", ""]
    if truth.direction is not None:
        pair = [_fmt(truth.direction, 6), _fmt(truth.translation, 6)]
    homography = [""] * 9 if truth.homography is None else [_fmt(v, 12) for v in truth.homography.ravel()]
    return [
        str(truth.frame), _fmt(truth.time_s, 6),
        *(_fmt(v, 4) for v in (box.centre_u_px, box.centre_v_px, box.x_px, box.y_px, box.width_px, box.height_px)),
        *pair, _fmt(truth.road_width_frac, 6), *homography,
        _fmt(nav.position_m[0], 4), _fmt(nav.position_m[1], 4), _fmt(nav.heading_rad, 6),
        _fmt(pose.x_m, 4), _fmt(pose.y_m, 4), _fmt(pose.altitude_m, 4), _fmt(pose.yaw_rad, 6),
        _fmt(road.heading_rad, 6), _fmt(road.offset_m, 4),
    ]


def observation_meta(world, config: ObservationConfig) -> dict:
    """meta.json: camera, flight, world and seeds; no timestamps, so it is reproducible."""
    return {
        "uavpatrol_version": uavpatrol.__version__,
        "camera": {**config.intrinsics.to_dict(), "altitude_m": config.tracker.altitude_m,
                   "pitch_from_nadir_deg": math.degrees(config.tracker.pitch_from_nadir_rad)},
        "altitude_m": config.tracker.altitude_m,
        "pitch_from_nadir_deg": math.degrees(config.tracker.pitch_from_nadir_rad),
        "fps": config.fps,
        "frames": config.frames,
        "observation_seed": config.seed,
        "world": world.to_meta(),
        "route": list(config.route),
        "junction_lead_m": None if config.junction_lead_m is None else list(config.junction_lead_m),
        "lead_into": config.lead_into,
        "tracker": dataclasses.asdict(config.tracker),
        "navigator": dataclasses.asdict(config.navigator),
        "photometric": dataclasses.asdict(config.photometric),
        "look": None if config.look is None else dataclasses.asdict(config.look),
        "faults": [dataclasses.asdict(f) for f in config.faults],
        "video": {"file": "video.mp4", "codec": "h264", "crf": config.crf, "preset": config.preset},
        "truth_columns": TRUTH_COLUMNS,
    }


class _Encoder:
    """Encodes frames in a second thread; errors there surface in the caller's next call."""

    def __init__(self, writer: VideoWriter, depth: int = 6):
        self._writer, self._queue, self._error = writer, queue.Queue(maxsize=depth), None
        self._thread = threading.Thread(target=self._run, name="video-encoder", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while (frame := self._queue.get()) is not None:
            if self._error is None:
                try:
                    self._writer.write(frame)
                except BaseException as exc:  # handed to the caller, which re-raises it
                    self._error = exc

    def put(self, frame: np.ndarray) -> None:
        if self._error is not None:
            raise self._error
        self._queue.put(frame)

    def join(self) -> None:
        """Wait until every frame is encoded; re-raise an encoding error."""
        self._queue.put(None)
        self._thread.join()
        if self._error is not None:
            raise self._error

    def cancel(self) -> None:
        """Drop the frames still queued and stop the thread."""
        self._error = self._error or RuntimeError("encoding cancelled")
        self._queue.put(None)
        self._thread.join()


def write_observation(world, config: ObservationConfig, out_dir, progress: bool = True) -> Path:
    """Film ``config.frames`` frames into ``out_dir`` (video.mp4, truth.csv, meta.json); returns it.

    The folder is built under a temporary name and renamed at the end, so a failure
    leaves nothing that looks complete. Raises UserError if it cannot be written or the
    route is not a walk on ``world``'s roads.
    """
    if config.route:
        legs_from_nodes(world.roads, config.route)
    with atomic_output_dir(out_dir) as tmp:
        writer = VideoWriter(tmp / "video.mp4", config.width_px, config.height_px, config.fps,
                             crf=config.crf, preset=config.preset, threads=config.encoder_threads)
        encoder = _Encoder(writer)
        lines = [",".join(TRUTH_COLUMNS)]
        try:
            frames = tqdm(footage(world, config), total=config.frames, unit="frame",
                          desc="simulate observe", file=sys.stderr, disable=not progress)
            for frame, truth in frames:
                encoder.put(frame)
                lines.append(",".join(truth_row(truth)))
            encoder.join()
            writer.close()
        except BaseException:
            encoder.cancel()
            writer.abort()
            raise
        atomic_write_text(tmp / "truth.csv", "\n".join(lines) + "\n")
        atomic_write_json(tmp / "meta.json", observation_meta(world, config))
    return Path(out_dir)
