"""What a patrol leaves behind: report.json, track.csv, route.png (Fig. 5a) and video.mp4 (Fig. 6).

:func:`draw_route` and :func:`draw_failure` are pure drawing (the map image in, a new image
out; :func:`failure_window` says which part of the world a failed patrol's picture shows); the
writers are the I/O edge. Colours (BGR): planned route blue, flown track red, instruction zones yellow
with an arrow along the instructed heading, start green, end black-and-white.
"""

from __future__ import annotations

import csv
import io
import math

import cv2
import numpy as np

from uavpatrol.control.controller import ControlStep
from uavpatrol.evaluation.overlay import draw_prediction_on_frame
from uavpatrol.fileio import atomic_write_bytes, atomic_write_json, atomic_write_text
from uavpatrol.models.decode import Prediction
from uavpatrol.patrol.route import Route
from uavpatrol.patrol.runner import TRACK_FIELDS
from uavpatrol.sim.map_render import MapTransform
from uavpatrol.video import VideoWriter

ROUTE_BLUE = (200, 120, 0)
TRACK_RED = (0, 0, 230)
ZONE_YELLOW = (0, 220, 255)
START_GREEN = (0, 180, 0)


def track_csv(rows: list[dict]) -> str:
    """The per-frame rows as CSV text (header :data:`~uavpatrol.patrol.runner.TRACK_FIELDS`)."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=TRACK_FIELDS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()


def draw_route(map_bgr: np.ndarray, transform: MapTransform, route_line_m: np.ndarray, route: Route,
               track_xy_m: np.ndarray, instructions=None) -> np.ndarray:
    """A copy of the map with the planned route, the instructions (``instructions``, default
    the route's own) and the flown track on it. Lines are ~6 m wide, at most 6 px."""
    out = map_bgr.copy()
    scale = 1.0 / transform.metres_per_px
    thick = max(2, min(6, int(round(6 * scale))))

    def px(points):
        u, v = transform.px_from_xy(np.asarray(points)[:, 0], np.asarray(points)[:, 1])
        return np.round(np.column_stack([u, v])).astype(np.int32)

    overlay = out.copy()
    cv2.polylines(overlay, [px(route_line_m)], False, ROUTE_BLUE, thick * 2, cv2.LINE_AA)
    cv2.addWeighted(overlay, 0.55, out, 0.45, 0.0, dst=out)
    for ins in route.instructions if instructions is None else instructions:
        if ins.point_m is None:
            continue  # a button or phrase: no place on the map
        (cu, cv_), = px([ins.point_m])
        radius = int(round((ins.radius_m or 60.0) * scale))
        cv2.circle(out, (int(cu), int(cv_)), radius, ZONE_YELLOW, max(1, thick // 2), cv2.LINE_AA)
        tip = (ins.point_m[0] + 0.8 * (ins.radius_m or 60.0) * math.cos(ins.yaw_rad),
               ins.point_m[1] + 0.8 * (ins.radius_m or 60.0) * math.sin(ins.yaw_rad))
        (tu, tv), = px([tip])
        cv2.arrowedLine(out, (int(cu), int(cv_)), (int(tu), int(tv)), ZONE_YELLOW, thick, cv2.LINE_AA, tipLength=0.3)
    if len(track_xy_m) >= 2:
        cv2.polylines(out, [px(track_xy_m)], False, TRACK_RED, max(1, thick // 2 + 1), cv2.LINE_AA)
    (su, sv), = px([route.start_m])
    cv2.circle(out, (int(su), int(sv)), thick * 2, START_GREEN, -1, cv2.LINE_AA)
    (eu, ev), = px([route.end_m])
    cv2.circle(out, (int(eu), int(ev)), thick * 2, (0, 0, 0), -1, cv2.LINE_AA)
    cv2.circle(out, (int(eu), int(ev)), thick, (255, 255, 255), -1, cv2.LINE_AA)
    legend = [("planned route", ROUTE_BLUE), ("flown", TRACK_RED), ("instruction zone", ZONE_YELLOW),
              ("start", START_GREEN)]
    box = out[4:12 + 22 * len(legend), 4:170]
    box[:] = (box * 0.35).astype(np.uint8)  # a dark box under the legend
    for k, (text, colour) in enumerate(legend):
        y = 24 + 22 * k
        cv2.rectangle(out, (10, y - 12), (26, y + 2), colour, -1)
        cv2.putText(out, text, (32, y), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    return out


FAILURE_MARGIN_M = 60.0
FAILURE_MIN_SPAN_M = 240.0
FAILURE_MAX_PX = 800


def failure_window(route_line_m: np.ndarray, progress_m: float, track_xy_m: np.ndarray,
                   max_px: int = FAILURE_MAX_PX) -> MapTransform:
    """The square map window [m] around where a patrol left its route: the route's point at
    ``progress_m`` (the farthest it got) and the drone's last position, with
    :data:`FAILURE_MARGIN_M` around both, at least :data:`FAILURE_MIN_SPAN_M` across, drawn
    at most ``max_px`` pixels wide (0.3 m/px for the smallest window)."""
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(route_line_m, axis=0), axis=1))])
    reached = np.array([np.interp(progress_m, arc, route_line_m[:, 0]), np.interp(progress_m, arc, route_line_m[:, 1])])
    ends = np.vstack([reached, np.asarray(track_xy_m, float)[-1]])
    low, high = ends.min(axis=0) - FAILURE_MARGIN_M, ends.max(axis=0) + FAILURE_MARGIN_M
    span = max(FAILURE_MIN_SPAN_M, float(np.max(high - low)))
    centre = (low + high) / 2.0
    metres_per_px = span / max_px
    return MapTransform(metres_per_px, float(centre[0] - span / 2), float(centre[1] + span / 2), max_px, max_px)


def draw_failure(view_bgr: np.ndarray, transform: MapTransform, route_line_m: np.ndarray, route: Route,
                 track_xy_m: np.ndarray, instructions, caption: str) -> np.ndarray:
    """:func:`draw_route` on a :func:`failure_window` view, the drone's end marked (a red
    ring) and ``caption`` (e.g. the world, the policy and why the patrol ended) along the foot."""
    out = draw_route(view_bgr, transform, route_line_m, route, track_xy_m, instructions)
    u, v = transform.px_from_xy(*np.asarray(track_xy_m, float)[-1])
    cv2.circle(out, (int(round(float(u))), int(round(float(v)))), 14, TRACK_RED, 3, cv2.LINE_AA)
    band = out[-34:]
    band[:] = (band * 0.35).astype(np.uint8)  # a dark band under the caption
    cv2.putText(out, caption, (10, out.shape[0] - 12), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 1,
                cv2.LINE_AA)
    return out


def overlay_frame(frame_bgr: np.ndarray, prediction: Prediction | None, step: ControlStep, threshold: float,
                  time_s: float) -> np.ndarray:
    """The Fig. 6 overlay (density fan, candidates, chosen in yellow, translation bar) plus a
    status line; the status line alone on a frame without a prediction (the policy failed)."""
    chosen = None if step.chosen is None else step.chosen.direction
    out = frame_bgr.copy() if prediction is None else draw_prediction_on_frame(
        frame_bgr, prediction.mixture, prediction.translation, chosen_direction=chosen, threshold=threshold)
    status = f"{time_s:6.1f} s  {step.mode}"
    if step.instruction_id is not None:
        status += f"  instruction {step.instruction_id}"
    cv2.putText(out, status, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(out, status, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    return out


class OverlayVideo:
    """Every frame with its overlay, into an H.264 MP4 (atomic: temporary name, renamed on close).

    Frames are enlarged ``scale`` times before drawing (H.264 needs even sizes, and the
    400x225 camera frame has an odd height).
    """

    def __init__(self, path, width_px: int, height_px: int, fps: float, threshold: float, dt_s: float,
                 scale: int = 2):
        self.size = (width_px * scale + (width_px * scale) % 2, height_px * scale + (height_px * scale) % 2)
        self.writer = VideoWriter(path, *self.size, fps, crf=26)
        self.threshold, self.dt_s, self.frames = threshold, dt_s, 0

    def __call__(self, frame_bgr: np.ndarray, prediction: Prediction | None, step: ControlStep) -> None:
        big = cv2.resize(frame_bgr, self.size, interpolation=cv2.INTER_LINEAR)
        self.writer.write(overlay_frame(big, prediction, step, self.threshold, self.frames * self.dt_s))
        self.frames += 1

    def close(self):
        return self.writer.close()

    def abort(self) -> None:
        self.writer.abort()


def write_outputs(folder, report: dict, rows: list[dict], route_png: np.ndarray | None, route: Route) -> None:
    """report.json, track.csv, route.json and (if drawn) route.png into ``folder``."""
    atomic_write_json(folder / "report.json", report)
    atomic_write_text(folder / "track.csv", track_csv(rows))
    atomic_write_json(folder / "route.json", route.to_dict())
    if route_png is not None:
        ok, png = cv2.imencode(".png", route_png)
        if not ok:
            raise RuntimeError("PNG encoding of the route map failed")
        atomic_write_bytes(folder / "route.png", png.tobytes())
