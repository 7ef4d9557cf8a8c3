"""Algorithm 1 end to end: frames in, labelled dataset folder out.

For each frame ``k`` the tracker finds the navigator centre ``c_k`` and the matcher the
homography ``H_{k-1<-k}``. Frames tracked with unbroken homographies form a *segment*,
in which any frame's centre can be seen from any other frame through the chained
homographies. Every frame ``i`` whose crop is usable waits as a *reference* until a later
certain frame ``k`` lies far enough from it: half the minimum motion when the segment
reaches half the minimum motion behind ``i`` as well, else the full minimum motion. Its
label is the slope at ``i`` of a quadratic fitted to the certain centres of that window,
all seen from frame ``i`` (:func:`uavpatrol.labeling.labels.tangent_from_track`): the
walk's direction at frame ``i``, not the chord's halfway to ``k``. So every frame can be
labelled, not only every twentieth. A broken chain (no homography), a lost navigator,
the stop rule or the end of the video turn waiting references into skipped frames with
the reason; nothing gets a made-up label. A lost navigator is searched for in each later
frame (:class:`~uavpatrol.labeling.reacquire.NavigatorSearch`, both methods); the track
resumes, as a new segment, once they are found with confidence.

Methods (measured by ``uavpatrol bench label`` on 900-frame 1920x1080 simulator clips,
world seeds 600 nadir / 601 oblique 45 deg, photometric effects on; docs/benchmarks.md):

* ``fast`` (default): :class:`~uavpatrol.labeling.tracker.PatchTracker` on full-resolution
  grayscale inside a small window around the position predicted from the camera motion
  (blurred copies of the key patch for motion-blurred frames),
  :class:`~uavpatrol.labeling.matching.FlowMatcher` at 480 px width, decoding in a
  background thread. Chosen because it is both faster and more accurate than the
  paper's method (docs/benchmarks.md). Whole-pixel CSRT boxes
  cost ~2 deg per label over a 20 px pair; sub-pixel matching and flow do not. Tried and
  dropped: LK with 400 corners, a 15 px window and 3 levels (3x slower, no more accurate);
  frame-to-frame templates (0.03 px/frame drift, 2.5 deg bias); a key patch refreshed from
  blurred frames (lost the navigator in long blur episodes). No direction smoothing: the
  fit already spans ~20 px of walk.
* ``sift-full``: the paper's method: CSRT on full-resolution colour frames, SIFT matching
  on full-resolution frames, 3-value direction averaging. About 1.5 s a frame on an idle
  core, 10 s a frame on this machine under load: hundreds of times slower.
"""

from __future__ import annotations

import math
import shutil
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from uavpatrol.errors import UserError
from uavpatrol.labeling.crops import crop_ahead
from uavpatrol.labeling.frames import FrameSource
from uavpatrol.labeling.labels import (MIN_MOTION_PX_AT_REFERENCE, LabelRules, beyond_stop_distance,
                                      label_from_tangent, smooth_directions, tangent_from_track)
from uavpatrol.labeling.matching import FlowConfig, FlowMatcher, SiftConfig, SiftMatcher
from uavpatrol.labeling.reacquire import NavigatorSearch, SearchConfig
from uavpatrol.labeling.tracker import CsrtTracker, PatchTracker, PatchTrackerConfig
from uavpatrol.labeling.writer import DatasetWriter

METHODS = ("fast", "sift-full")


@dataclass(frozen=True)
class LabelConfig:
    """How to label. ``smoothing_window``: directions averaged (``None`` = the method's
    default: 1 for fast, 3 for sift-full); ``max_pair_frames``: a reference frame whose
    navigator has not moved the minimum motion after this many frames is skipped."""

    method: str = "fast"
    min_motion_px_at_1920: float = MIN_MOTION_PX_AT_REFERENCE
    smoothing_window: int | None = None
    max_pair_frames: int = 150
    image_format: str = "png"
    flow: FlowConfig = field(default_factory=FlowConfig)
    sift: SiftConfig = field(default_factory=SiftConfig)
    patch: PatchTrackerConfig = field(default_factory=PatchTrackerConfig)
    search: SearchConfig = field(default_factory=SearchConfig)

    def __post_init__(self):
        if self.method not in METHODS:
            raise UserError(f"unknown labelling method {self.method!r}; choose one of {', '.join(METHODS)}")
        if not self.min_motion_px_at_1920 > 0:
            raise UserError(f"minimum motion must be positive, got {self.min_motion_px_at_1920} px")
        if self.max_pair_frames < 1:
            raise UserError(f"max pair frames must be at least 1, got {self.max_pair_frames}")

    @property
    def window(self) -> int:
        if self.smoothing_window is not None:
            return self.smoothing_window
        return 3 if self.method == "sift-full" else 1

    def to_dict(self) -> dict:
        return {**asdict(self), "smoothing_window": self.window}


@dataclass
class _Point:
    """A tracked frame of a segment. ``to_first``: the homography mapping this frame into the
    segment's first frame; ``matches``, ``inliers``, ``reprojection_px``: of the pair from the
    frame before (none for the first)."""

    frame: int
    centre: tuple[float, float]
    certain: bool
    score: float
    to_first: np.ndarray
    from_first: np.ndarray
    matches: int = 1 << 30
    inliers: int = 1 << 30
    reprojection_px: float = 0.0


class _Segment:
    """An unbroken stretch of tracked frames: every consecutive pair has a homography."""

    def __init__(self):
        self.points: dict[int, _Point] = {}

    def add(self, frame: int, centre, certain: bool, score: float, pair=None) -> None:
        if pair is None:
            self.points[frame] = _Point(frame, centre, certain, score, np.eye(3), np.eye(3))
        else:
            to_first = self.points[frame - 1].to_first @ pair.matrix
            self.points[frame] = _Point(frame, centre, certain, score, to_first, np.linalg.inv(to_first),
                                        pair.matches, pair.inliers, pair.reprojection_px)

    def warped(self, frame: int, into: int) -> np.ndarray:
        """The centre of ``frame`` seen in frame ``into``."""
        point = self.points[frame]
        u, v, w = self.points[into].from_first @ (point.to_first @ (point.centre[0], point.centre[1], 1.0))
        return np.array((u / w, v / w))

    def forget_before(self, frame: int) -> None:
        for old in [f for f in self.points if f < frame]:
            del self.points[old]


@dataclass
class _Reference:
    """A frame waiting for the frame that completes its label: the first later certain frame
    at least ``need_px`` away (half the minimum motion when the track reaches that far
    behind it, from ``first_frame`` on; else the full minimum motion)."""

    frame: int
    centre: tuple[float, float]
    image: np.ndarray
    score: float
    first_frame: int
    need_px: float


@dataclass
class LabelSummary:
    """What one labelling run produced."""

    out_dir: Path
    frames: int
    labelled: int
    skipped: int
    status: str
    message: str
    seconds: float
    reasons: dict = field(default_factory=dict)

    @property
    def frames_per_second(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else math.nan


def validate_box(box, width: int, height: int, frame: int = 0):
    """UserError unless ``box = (x, y, w, h)`` [px] is finite, at least 3x3 and inside the frame."""
    x, y, w, h = box
    if not all(math.isfinite(v) for v in box):
        raise UserError(f"navigator box {tuple(box)} holds a value that is not a finite number; "
                        "give X,Y,W,H in pixels")
    if not (w >= 3 and h >= 3):
        raise UserError(f"navigator box {w}x{h} px is too small; give a box of at least 3x3 px")
    if x < 0 or y < 0 or x + w > width or y + h > height:
        raise UserError(f"navigator box x={x}, y={y}, w={w}, h={h} lies outside the {width}x{height} frame; "
                        f"give a box inside frame {frame}")


def _summarise_reason(reason: str) -> str:
    return reason.split(" (")[0].split(":")[0]


class _Labeller:
    """The per-frame state machine of Algorithm 1 (see the module docstring)."""

    def __init__(self, config: LabelConfig, writer: DatasetWriter, width: int, height: int, box,
                 road_widths: dict[int, float]):
        self.config, self.writer, self.road_widths = config, writer, road_widths
        self.width, self.height = width, height
        self.box_w, self.box_h = float(box[2]), float(box[3])
        self.rules = LabelRules.for_width(width, config.window, config.min_motion_px_at_1920)
        if config.method == "fast":
            self.tracker, self.matcher, self.colour = PatchTracker(config.patch), FlowMatcher(config.flow), False
        else:
            self.tracker, self.matcher, self.colour = CsrtTracker(), SiftMatcher(config.sift), True
        self.box = box
        # Below this tracker score a position is too uncertain for a label (PatchTracker:
        # its key-patch threshold; CSRT keeps no score, NaN, and is always taken).
        self.min_certain_score = config.patch.keep_score if config.method == "fast" else -math.inf
        self.centre = None
        self.search: NavigatorSearch | None = None
        self.segment = _Segment()
        self.lost_reason = ""
        self.references: list[_Reference] = []
        self.rows: list[dict] = []

    def _box_at(self, centre):
        return (centre[0] - self.box_w / 2, centre[1] - self.box_h / 2, self.box_w, self.box_h)

    def _fail_references(self, reason: str):
        for ref in self.references:
            self.writer.skip(ref.frame, reason)
        self.references = []

    def add_frame(self, k: int, bgr: np.ndarray, gray: np.ndarray) -> bool:
        """Process frame ``k``; False once labelling has stopped for the rest of the video."""
        image_for_tracker = bgr if self.colour else gray
        if self.search is None:
            self.centre = self.tracker.start(image_for_tracker, self.box)
            self.search = NavigatorSearch(gray, self.box, self.config.search)
            self.matcher.add(gray, self.box)
            self.segment.add(k, self.centre, True, 1.0)
            return self._add_reference(k, bgr, 1.0)
        pair = self.matcher.add(gray, self._box_at(self.centre) if self.centre else None)
        if self.lost_reason:
            return self._search(k, bgr, gray, image_for_tracker)
        result = self.tracker.update(image_for_tracker, pair.matrix)
        if result.centre is None:
            self.lost_reason = f"{result.reason} at frame {k}"
            self._fail_references(self.lost_reason)
            self.writer.skip(k, self.lost_reason)
            self.search.lost(self.centre, self.tracker.key_patch)
            self.centre = None
            return True
        self.centre, score = result.centre, result.score
        certain = not score < self.min_certain_score
        if pair.matrix is None:
            self._fail_references(f"no homography between frames {k - 1} and {k}: {pair.reason}")
            self.segment = _Segment()
            self.segment.add(k, self.centre, certain, score)
        else:
            self.segment.add(k, self.centre, certain, score, pair)
            if certain:
                self._advance_references(k, score)
        return self._add_reference(k, bgr, score)

    def _search(self, k: int, bgr, gray, image_for_tracker) -> bool:
        """Frame ``k`` while the navigator is lost: search; resume where found with confidence."""
        step = self.search.step(gray)
        if step.centre is None:
            self.writer.skip(k, self.lost_reason)
            return True
        self.lost_reason = ""
        self.centre = self.tracker.restart(image_for_tracker, self._box_at(step.centre))
        self.segment = _Segment()
        self.segment.add(k, self.centre, True, step.score)
        return self._add_reference(k, bgr, step.score)

    def _add_reference(self, k: int, bgr: np.ndarray, score: float) -> bool:
        """Frame ``k`` (navigator at ``self.centre``) waits for its pair frame, or is skipped;
        False when the stop rule ends labelling."""
        if beyond_stop_distance(self.centre, self.width, self.height, self.rules):
            self.lost_reason = (f"stopped at frame {k}: navigator more than {self.rules.stop_distance_px:.0f} px "
                                "from the bottom centre (stop rule)")
            self._fail_references(self.lost_reason)
            self.writer.skip(k, self.lost_reason)
            return False
        image, reason = crop_ahead(bgr, self.centre, self.box_h)
        if score < self.min_certain_score:
            self.writer.skip(k, f"navigator position uncertain (correlation {score:.2f}; blur or glare)")
        elif image is None:
            self.writer.skip(k, reason)
        else:
            first, need = k, self.rules.min_motion_px
            half = self.rules.min_motion_px / 2
            for e in range(k - 1, k - self.config.max_pair_frames, -1):
                point = self.segment.points.get(e)
                if point is None:
                    break
                if point.certain and math.dist(self.segment.warped(e, k), self.centre) >= half:
                    first, need = e, half
                    break
            self.references.append(_Reference(k, self.centre, image, score, first, need))
        oldest = min((r.first_frame for r in self.references), default=k)
        self.segment.forget_before(min(oldest, k - self.config.max_pair_frames))
        return True

    def _advance_references(self, k: int, score: float):
        """Label the waiting references that certain frame ``k`` is far enough from.
        A frame whose navigator position is uncertain is never a pair frame."""
        waiting = []
        for ref in self.references:
            warped = self.segment.warped(k, ref.frame)
            if math.dist(ref.centre, warped) >= ref.need_px:
                self._label(ref, k, score)
            elif k - ref.frame >= self.config.max_pair_frames:
                self.writer.skip(ref.frame, f"navigator moved less than {self.rules.min_motion_px:.1f} px "
                                            f"in {self.config.max_pair_frames} frames")
            else:
                waiting.append(ref)
        self.references = waiting

    def _label(self, ref: _Reference, k: int, score: float):
        points = [self.segment.points[f] for f in range(ref.first_frame, k + 1)]
        used = [p for p in points if p.certain]
        times = [p.frame - ref.frame for p in used]
        centres = [self.segment.warped(p.frame, ref.frame) for p in used]
        tangent = tangent_from_track(times, centres)
        direction, translation = label_from_tangent(ref.centre, tangent, self.width, self.height, self.box_h)
        pairs = points[1:]
        row = {"frame": ref.frame, "direction": direction, "translation": translation,
               "road_width_frac": self.road_widths.get(ref.frame), "matches": min(p.matches for p in pairs),
               "inliers": min(p.inliers for p in pairs), "reprojection_px": max(p.reprojection_px for p in pairs),
               "tracker_score": min(ref.score, score), "pair_frame": k}
        self.rows.append(row)
        self.writer.add_label(row, ref.image)

    def finish(self, last_frame: int, reason: str):
        self._fail_references(reason or f"video ended at frame {last_frame} before the navigator moved "
                                        f"{self.rules.min_motion_px:.1f} px")
        if self.config.window > 1 and self.rows:
            rows = sorted(self.rows, key=lambda r: r["frame"])
            smoothed = smooth_directions([r["frame"] for r in rows], [r["direction"] for r in rows],
                                         self.config.window)
            for row, value in zip(rows, smoothed):
                row["direction"] = float(value)
                self.writer.labels[row["frame"]]["direction"] = float(value)


def label_video(source_path, box, out_dir, config: LabelConfig = LabelConfig(), road_widths=None,
                on_frame=None, max_frames: int | None = None, start_frame: int = 0) -> LabelSummary:
    """Label the navigator video (or folder of frames) ``source_path`` into ``out_dir``.

    ``box``: the navigator ``(x, y, w, h)`` [px] in frame ``start_frame`` (default 0: the
    first); earlier frames are decoded and passed over (they get no row at all).
    ``road_widths``: optional ``frame -> road_width_frac``. ``on_frame(index)`` is called
    after each labelled frame (progress). ``max_frames``: label at most this many frames
    from ``start_frame`` on. Frame numbers in the dataset are the source's.
    Raises UserError for an unreadable source or a box outside the frame (nothing written);
    input that breaks later (damaged video, lost navigator) still gives a dataset folder
    with the good part, the skipped frames and the reason in ``meta.json``.
    """
    started = time.perf_counter()
    if start_frame < 0:
        raise UserError(f"the start frame must be >= 0, got {start_frame}")
    source = FrameSource(source_path)
    try:
        if source.frame_count and start_frame >= source.frame_count:
            raise UserError(f"start frame {start_frame} lies beyond the end of {source_path} "
                            f"({source.frame_count} frames)")
        validate_box(box, source.width_px, source.height_px, start_frame)
        writer = DatasetWriter(out_dir, config.image_format)
        labeller = _Labeller(config, writer, source.width_px, source.height_px, box, road_widths or {})
        frames, status, message, running = 0, "complete", "", True
        try:
            for k, bgr, gray in source:
                if k < start_frame:
                    continue
                if max_frames is not None and k >= start_frame + max_frames:
                    break
                frames = k + 1
                if running:
                    running = labeller.add_frame(k, bgr, gray)
                else:
                    writer.skip(k, labeller.lost_reason)
                if on_frame is not None:
                    on_frame(k)
            if source.error:
                status, message = "partial", source.error
            elif source.frame_count and frames < source.frame_count and max_frames is None:
                status, message = "partial", (f"{source_path} ended after {frames} of its {source.frame_count} "
                                              "frames: the file is truncated")
        except BaseException as exc:
            status, message = "interrupted", f"{type(exc).__name__}: {exc}"
            labeller.finish(frames - 1, f"labelling interrupted at frame {frames - 1}")
            _finish(writer, labeller, source_path, box, config, frames, status, message, started, start_frame)
            raise
        if frames <= start_frame:
            shutil.rmtree(writer.tmp_dir, ignore_errors=True)
            raise UserError(f"{source_path} ended after {frames} frames, before the start frame {start_frame}")
        labeller.finish(frames - 1, f"video damaged after frame {frames - 1}" if status == "partial" else "")
        return _finish(writer, labeller, source_path, box, config, frames, status, message, started, start_frame)
    finally:
        source.close()


def _finish(writer, labeller, source_path, box, config, frames, status, message, started,
            start_frame: int = 0) -> LabelSummary:
    if labeller.lost_reason and not message:
        message = labeller.lost_reason
    reasons: dict[str, int] = {}
    for reason in writer.skipped.values():
        key = _summarise_reason(reason)
        reasons[key] = reasons.get(key, 0) + 1
    seconds = time.perf_counter() - started
    meta = {"source": str(source_path), "box": [float(v) for v in box], "start_frame": start_frame,
            "method": config.method,
            "parameters": config.to_dict(), "frame_width_px": labeller.width,
            "frame_height_px": labeller.height, "frames": frames, "status": status, "message": message,
            "skip_reasons": reasons, "seconds": round(seconds, 3),
            "min_motion_px": labeller.rules.min_motion_px, "stop_distance_px": labeller.rules.stop_distance_px}
    path = writer.finish(meta)
    return LabelSummary(path, frames - start_frame, len(writer.labels), len(writer.skipped), status, message,
                        seconds, reasons)
