import cv2
import numpy as np

from uavpatrol.labeling.tracker import CsrtTracker, PatchTracker

from .synthetic import render


def test_patch_tracker_follows_the_navigator_to_a_tenth_of_a_pixel():
    footage = render(frames=40, walk_heading_deg=-35, speed_px=1.5, seed=5)
    tracker = PatchTracker()
    grays = [cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) for f in footage.frames]
    tracker.start(grays[0], footage.box(0))
    errors = []
    for k in range(1, len(grays)):
        result = tracker.update(grays[k], footage.into_previous[k])
        errors.append(np.hypot(*(np.asarray(result.centre) - footage.centres[k])))
        assert result.score > 0.8
    assert max(errors) < 0.2, max(errors)


def test_patch_tracker_reports_a_navigator_leaving_the_frame():
    footage = render(frames=30, walk_heading_deg=-90, speed_px=6.0, navigator_start=(560, 270), seed=6)
    tracker = PatchTracker()
    grays = [cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) for f in footage.frames]
    tracker.start(grays[0], footage.box(0))
    reasons = [tracker.update(g, h).reason for g, h in zip(grays[1:], footage.into_previous[1:])]
    assert "navigator left the frame" in reasons


def test_csrt_tracks_within_two_pixels():
    """CSRT boxes are whole pixels: its centre is good to about a pixel, not better."""
    footage = render(frames=20, seed=7)
    tracker = CsrtTracker()
    tracker.start(footage.frames[0], footage.box(0))
    for k in range(1, 20):
        result = tracker.update(footage.frames[k])
        assert np.hypot(*(np.asarray(result.centre) - footage.centres[k])) < 2.0
