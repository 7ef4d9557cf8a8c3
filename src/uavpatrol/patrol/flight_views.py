"""Labelled views from a patrol's own flight: what the network saw where the policy flew it.

A network trained only on views along a walker's path never sees the places its own
flight drifts into: half into a crossing, yawed across it, past a corner. Recording the
views a patrol flies through, labelled from the route, and training on them as well is
imitation learning's answer to that drift (DAgger: the learner flies, the expert labels).

Every ``every``-th frame of the patrol, the network's view (the band of the frame,
:func:`uavpatrol.data.preprocess.cut_flight_view`, resized as in flight) is kept with
labels from the world's geometry as :mod:`uavpatrol.evaluation.views` gives them, the
route standing in for the walker: the road is the route's, at the route point
``ahead_m`` beyond the one nearest to the ground under the band's bottom centre, oriented
along the route. ``ahead_m`` defaults to where the controller starts a map instruction's
turn (``ControllerConfig.map_turn_lead_m``, 10 m before the junction): from there on the
label is the road the route turns into, as the drone turns (a nearer reference labels a
drone already turning with the road it leaves);
a junction 0-20 m ahead gives its visible branches as branch targets. A view whose
ground point lies farther than ``max_route_distance_m`` from the route is not kept (no
label says where a lost drone's route lies).
"""

from __future__ import annotations

import math

import numpy as np

from uavpatrol.control.config import ControllerConfig
from uavpatrol.data.preprocess import cut_flight_view, resize_view
from uavpatrol.evaluation.views import band_ground_point, flight_view_labels, view_row
from uavpatrol.geometry.view import flight_view
from uavpatrol.patrol.route import Route, RouteProgress


class FlightViewRecorder:
    """Collects labelled views of one patrol (:meth:`frame_seen` as the runner's ``on_frame``)."""

    def __init__(self, route: Route, roads, every: int, max_route_distance_m: float = 20.0,
                 ahead_m: float = ControllerConfig().map_turn_lead_m):
        if every < 1:
            raise ValueError(f"every must be >= 1 frame, got {every}")
        if ahead_m < 0:
            raise ValueError(f"ahead_m must be >= 0 m, got {ahead_m}")
        self.route, self.roads, self.every, self.ahead_m = route, roads, every, ahead_m
        self.max_route_distance_m = max_route_distance_m
        self.progress = RouteProgress(route, roads)
        self.leg_starts_m = route.leg_start_arcs_m(roads)
        self.env = None
        self.frames = 0
        self.views: list[tuple[np.ndarray, dict]] = []
        """``[(view (100, 400, 3) uint8 BGR, labels.csv row without "image")]``."""

    def fly_in(self, env) -> None:
        """Read the camera's true pose from ``env`` (a :class:`uavpatrol.sim.env.PatrolEnv`)."""
        self.env = env

    def frame_seen(self, frame_bgr: np.ndarray, prediction=None, decision=None) -> None:
        """One patrol frame (H, W, 3) uint8 BGR, taken at the env's current pose; every
        ``every``-th is kept with its labels (the prediction and decision are not used)."""
        if self.env is None:
            raise RuntimeError("the recorder reads the camera pose from the patrol's env: call fly_in(env) first")
        pose, intrinsics = self.env.pose, self.env.intrinsics
        self.progress.update((pose.x_m, pose.y_m))
        index, self.frames = self.frames, self.frames + 1
        if index % self.every:
            return
        rect = flight_view(intrinsics.width_px, intrinsics.height_px)
        reference = self.route_reference(band_ground_point(intrinsics, pose, rect))
        if reference is None:
            return
        point, heading, road_id = reference
        labels = flight_view_labels(self.roads, intrinsics, pose, rect, point, heading, road_id)
        self.views.append((resize_view(cut_flight_view(frame_bgr)),
                           view_row(self.roads, intrinsics, pose, rect, labels, heading, index, walk=0)))

    def route_reference(self, ground_m) -> tuple[np.ndarray, float, int] | None:
        """The route's point [m] ``ahead_m`` beyond its point nearest to ``ground_m``
        (searched around the flight's progress), the route's heading there [rad, CCW from
        east] and the road it is on; None when the route lies over ``max_route_distance_m`` away."""
        line, arc = self.progress.line, self.progress.arc
        lo = np.searchsorted(arc, self.progress.progress_m - self.progress.window_back_m)
        hi = np.searchsorted(arc, self.progress.progress_m + self.progress.window_ahead_m, side="right")
        distances = np.linalg.norm(line[lo:hi] - np.asarray(ground_m, float), axis=1)
        k = int(np.argmin(distances))
        if distances[k] > self.max_route_distance_m:
            return None
        at = min(float(arc[lo + k]) + self.ahead_m, float(arc[-1]))
        j = int(np.clip(np.searchsorted(arc, at), 1, len(arc) - 1))
        step = line[j] - line[j - 1]
        point = line[j - 1] + (at - arc[j - 1]) / max(arc[j] - arc[j - 1], 1e-9) * step
        leg = max(int(np.searchsorted(self.leg_starts_m, at, side="right")) - 1, 0)
        return point, math.atan2(step[1], step[0]), self.route.legs[leg][0]
