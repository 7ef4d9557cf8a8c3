"""Recording a flight for later labelling: the camera at full resolution, with times and telemetry.

``fly --record DIR`` writes, beside the flight log:

- ``DIR/frames/000000.jpg ...``: every camera frame the recorder could keep, at the
  resolution it arrived in (JPEG quality :data:`JPEG_QUALITY`), named in order, so that
  ``uavpatrol label DIR/frames --box ... --out DATASET`` reads them as its frame folder;
- ``DIR/frames.csv``: one row per kept frame: its file, the link's frame index, its
  capture and arrival times (``*_time_s``: seconds since the recording started, on the
  monotonic clock; ``arrival_unix_s``: wall clock, to match a ``.tlog``; ``source_time_s``:
  the sender's own time stamp where the wire carries one, as the sim protocol does) and the latest
  telemetry then (position [m], altitude [m], yaw [rad], WGS84 [deg], battery [%], mode);
- ``DIR/recording.json``: frames kept, frames the link delivered that were skipped
  while a frame was being written (``skipped``), the frame size;
- ``DIR/flight.tlog`` over MAVLink: everything the autopilot sent, with time stamps, as
  QGroundControl and MAVExplorer read it (:meth:`uavpatrol.link.base.DroneLink.record_wire`).

The recorder runs in its own thread and reads the link's latest frame, so it never
slows the 10 Hz loop: when writing falls behind, frames are skipped and counted.
"""

from __future__ import annotations

import csv
import json
import threading
import time
from pathlib import Path

import cv2

from uavpatrol.errors import UserError
from uavpatrol.link.base import DroneLink

JPEG_QUALITY = 95
COLUMNS = ("file", "link_index", "capture_time_s", "arrival_time_s", "arrival_unix_s", "source_time_s", "x_m", "y_m",
           "altitude_m", "yaw_rad", "lat_deg", "lon_deg", "battery_percent", "mode")


class FlightRecorder:
    """Writes ``link``'s frames and telemetry under ``folder`` from :meth:`start` to :meth:`stop`."""

    def __init__(self, link: DroneLink, folder):
        self.link = link
        self.folder = Path(folder)
        self.kept = 0
        self.skipped = 0
        self.size_px: tuple[int, int] | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._t0 = time.monotonic()

    def start(self) -> "FlightRecorder":
        """Create the folder (UserError if impossible) and start recording."""
        try:
            (self.folder / "frames").mkdir(parents=True, exist_ok=True)
            self._csv_file = (self.folder / "frames.csv").open("w", newline="", encoding="utf-8")
        except OSError as exc:
            raise UserError(f"cannot record the flight in {self.folder} ({exc.strerror}); give --record a "
                            "writable folder") from exc
        self._csv = csv.writer(self._csv_file)
        self._csv.writerow(COLUMNS)
        self._t0 = time.monotonic()
        self._thread = threading.Thread(target=self._run, name="flight recorder", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> dict:
        """Stop, close the files and write ``recording.json``; returns what it holds."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
        self._csv_file.close()
        summary = {"frames": self.kept, "skipped": self.skipped,
                   "width_px": None if self.size_px is None else self.size_px[0],
                   "height_px": None if self.size_px is None else self.size_px[1],
                   "jpeg_quality": JPEG_QUALITY, "columns": list(COLUMNS)}
        (self.folder / "recording.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
        return summary

    def _run(self) -> None:
        last = -1
        while not self._stop.is_set():
            frame = self.link.wait_frame(last, time.monotonic() + 0.2)
            if frame is None:
                continue
            if last >= 0:
                self.skipped += frame.index - last - 1
            last = frame.index
            name = f"{self.kept:06d}.jpg"
            ok, jpeg = cv2.imencode(".jpg", frame.image_bgr, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
            if not ok:
                self.skipped += 1
                continue
            (self.folder / "frames" / name).write_bytes(jpeg.tobytes())
            height, width = frame.image_bgr.shape[:2]
            self.size_px = (int(width), int(height))
            t = self.link.telemetry()
            arrival_unix = time.time() - (time.monotonic() - frame.arrival_time_s)
            self._csv.writerow([
                f"frames/{name}", frame.index, f"{frame.capture_time_s - self._t0:.4f}",
                f"{frame.arrival_time_s - self._t0:.4f}", f"{arrival_unix:.4f}",
                "" if frame.source_time_s is None else f"{frame.source_time_s:.6f}",
                *(("",) * 8 if t is None else (
                    f"{t.x_m:.3f}", f"{t.y_m:.3f}", f"{t.altitude_m:.3f}", f"{t.yaw_rad:.5f}",
                    "" if t.lat_deg is None else f"{t.lat_deg:.8f}", "" if t.lon_deg is None else f"{t.lon_deg:.8f}",
                    f"{t.battery_percent:.1f}", t.mode))])
            self.kept += 1
            if self.kept % 30 == 0:
                self._csv_file.flush()
