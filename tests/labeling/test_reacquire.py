"""Finding a lost navigator again: the search on synthetic frames, and a simulator
recording with a 1 s blur and a 2 s exit from the frame labelled on both sides of the gap."""

import functools
import math

import cv2
import numpy as np
import pytest

from uavpatrol.labeling.pipeline import LabelConfig, label_video
from uavpatrol.labeling.reacquire import NavigatorSearch, SearchConfig, appearance_templates
from uavpatrol.labeling.truth import first_box, read_columns
from uavpatrol.labeling.writer import read_table
from uavpatrol.sim.observe import FootageFault, ObservationConfig, write_observation
from uavpatrol.sim.tracking_drone import TrackerConfig
from uavpatrol.sim.world import load_world

from .synthetic import ground_texture, navigator_sprite

SIZE = 15


@functools.lru_cache(maxsize=4)
def _ground(seed: int) -> np.ndarray:
    return cv2.cvtColor(ground_texture(800, seed)[:360, :640], cv2.COLOR_BGR2GRAY)


def _scene(seed: int, navigator_at=None, angle_deg: float = 0.0) -> np.ndarray:
    """A 640x360 grey ground frame, with the navigator sprite rotated by ``angle_deg`` at ``navigator_at``."""
    gray = _ground(seed).copy()
    if navigator_at is not None:
        sprite, alpha = navigator_sprite(SIZE)
        half = (SIZE - 1) / 2
        affine = cv2.getRotationMatrix2D((half, half), angle_deg, 1.0)
        affine[:, 2] += np.asarray(navigator_at) - half
        layer = cv2.warpAffine(cv2.cvtColor(sprite, cv2.COLOR_BGR2GRAY), affine, (640, 360))
        mask = cv2.warpAffine(alpha, affine, (640, 360))
        gray = np.clip(gray * (1 - mask) + layer * mask, 0, 255).astype(np.uint8)
    return gray


def _box(centre):
    return (centre[0] - SIZE / 2, centre[1] - SIZE / 2, SIZE, SIZE)


def test_templates_are_the_box_rotated_and_scaled():
    gray = _scene(1, (300.0, 200.0))
    templates = appearance_templates(gray, _box((300.0, 200.0)), 90.0, (1.0, 2.0))
    assert [t.shape for t in templates] == [(15, 15)] * 4 + [(31, 31)] * 4
    np.testing.assert_array_equal(templates[0], cv2.getRectSubPix(gray, (15, 15), (300.0, 200.0)))


def test_a_navigator_turned_and_far_away_is_found_in_the_whole_frame_after_confirmation():
    start = (320.0, 270.0)
    search = NavigatorSearch(_scene(2, start), _box(start), SearchConfig())
    search.lost(start, None)
    steps = []
    for k in range(45):
        where = (80.0 + 0.5 * k, 60.0)   # walked off to the top left, turned by 60 deg
        steps.append((where, search.step(_scene(2, where, angle_deg=60.0))))
    confirmed = [(where, step) for where, step in steps if step.centre is not None]
    assert confirmed, [s.reason for _, s in steps]
    where, step = confirmed[0]
    assert math.dist(where, step.centre) < 1.0
    first = steps.index(confirmed[0])
    assert first > SearchConfig().wide_frames   # only the whole-frame stage reaches that far
    assert all(s.candidate is not None for _, s in steps[first - 2:first + 1])


def test_ground_without_the_navigator_never_confirms():
    start = (320.0, 270.0)
    search = NavigatorSearch(_scene(3, start), _box(start), SearchConfig())
    search.lost(start, None)
    assert all(search.step(_scene(3 + k % 2)).centre is None for k in range(45))


@pytest.fixture(scope="module")
def gap_recording(tmp_path_factory):
    """Tuning world 720 filmed at 640x360 from 30 m (navigator ~14 px): motion blur of
    12 px (at 1920 px) from 2 s to 3 s, the camera swung 0.8 frame widths away from 4 s to 6 s."""
    faults = (FootageFault("blur", 2.0, 1.0, 12.0), FootageFault("exit", 4.0, 2.0, 0.8))
    config = ObservationConfig(frames=240, seed=3, width_px=640, height_px=360,
                               tracker=TrackerConfig(altitude_m=30.0), faults=faults, encoder_threads=1)
    folder = tmp_path_factory.mktemp("gap")
    observation = write_observation(load_world(720), config, folder / "observation", progress=False)
    label_video(observation / "video.mp4", first_box(observation / "truth.csv"), folder / "labeled", LabelConfig())
    return observation, folder / "labeled"


def test_a_blur_and_an_exit_are_bridged_and_nothing_is_labelled_out_of_view(gap_recording):
    observation, labeled = gap_recording
    truth = read_columns(observation / "truth.csv")
    rows = read_table(labeled / "labels.csv")
    frames = np.array([int(r["frame"]) for r in rows])
    errors = np.array([abs(float(r["direction"]) - truth["direction"][int(r["frame"])]) * 90 for r in rows])
    in_view = (truth["box_x"] >= 0) & (truth["box_x"] + truth["box_w"] <= 640)
    assert in_view[frames].all()                                  # a gap is skipped, never guessed
    assert np.mean(errors <= 5.0) >= 0.97, np.sort(errors)[-5:]
    blur = (frames >= 60) & (frames < 90)
    assert blur.sum() >= 25                                        # tracked through the blur
    assert ((frames > 20) & (frames < 60)).sum() >= 35 and (frames > 190).sum() >= 25   # both sides of the exit
    reasons = {r["reason"].split(" (")[0] for r in read_table(labeled / "skipped.csv")}
    assert any(r.startswith("navigator lost") or r.startswith("navigator left") for r in reasons), reasons
