import math

import cv2
import numpy as np

from uavpatrol.labeling.tracker import CsrtTracker, PatchTracker, PatchTrackerConfig

from uavpatrol.sim.photometric import motion_blur_kernel

from .synthetic import navigator_sprite, render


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


def track(footage, config):
    tracker = PatchTracker(config)
    grays = [cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) for f in footage.frames]
    tracker.start(grays[0], footage.box(0))
    return [tracker.update(g, h) for g, h in zip(grays[1:], footage.into_previous[1:])]


def test_a_walker_turning_through_motion_blur_is_held_by_the_turned_key():
    """A weaving walker turns 1.5 deg a frame while every frame from the third on is blurred
    (8 px at 45 deg), so the key cannot be re-taken: 45 deg of turn in 30 frames."""
    footage = render(frames=31, walk_heading_deg=10, speed_px=1.0, box_size_px=21, seed=3,
                     navigator_turn_deg=1.5, blur_from=(3, 8.0, 45.0))
    turned = track(footage, PatchTrackerConfig())
    assert all(r.centre is not None and r.score >= 0.75 for r in turned)
    errors = [np.hypot(*(np.asarray(r.centre) - footage.centres[k + 1])) for k, r in enumerate(turned)]
    assert max(errors) < 0.3, max(errors)
    unturned = track(footage, PatchTrackerConfig(turn_step_deg=0.0))
    assert unturned[-1].centre is None and "correlation below 0.75" in unturned[-1].reason


def test_a_turned_key_matching_away_from_the_prediction_is_not_believed():
    """A turned, blurred key can match a stripe of road marking along its length (a real
    labelling slid 8 px a frame along a double line): such a match 4 px from where the
    walker should be keeps the prediction, as uncertain."""
    rng = np.random.default_rng(1)
    ground = np.clip(110 + cv2.GaussianBlur(rng.normal(0, 8, (200, 300)), (0, 0), 1.0), 0, 255)
    sprite, alpha = navigator_sprite(21)
    sprite = cv2.cvtColor(sprite, cv2.COLOR_BGR2GRAY).astype(np.float64)

    def frame(centre, turn_deg, blur_px):
        affine = cv2.getRotationMatrix2D((10, 10), turn_deg, 1.0)
        affine[:, 2] += (centre[0] - 10, centre[1] - 10)
        mask = cv2.warpAffine(alpha, affine, (300, 200)).astype(np.float64)
        image = ground * (1 - mask) + cv2.warpAffine(sprite, affine, (300, 200)) * mask
        if blur_px:
            image = cv2.filter2D(image, -1, motion_blur_kernel(blur_px, math.radians(45)))
        return np.clip(image, 0, 255).astype(np.uint8)

    tracker = PatchTracker()
    tracker.start(frame((150, 100), 0, 0), (139.5, 89.5, 21, 21))
    turning = [tracker.update(frame((150, 100), 4 * k, 8), np.eye(3)) for k in range(1, 8)]
    assert all(r.score >= 0.75 and math.dist(r.centre, (150, 100)) < 0.2 for r in turning)
    jumped = tracker.update(frame((154, 100), 32, 8), np.eye(3))
    assert math.dist(jumped.centre, (150, 100)) < 0.2 and jumped.score < 0.75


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
