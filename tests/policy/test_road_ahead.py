"""The road-ahead check: synthetic frames with known pavement, and simulator frames at a
junction the network loses the straight road at and at a sharp corner."""

import math

import numpy as np
import pytest

from uavpatrol.control.controller import choose_candidate
from uavpatrol.geometry.camera import CameraIntrinsics, CameraPose
from uavpatrol.models.decode import Prediction
from uavpatrol.models.mixture import Mixture, candidates
from uavpatrol.policy.road_ahead import (
    RoadAheadConfig, check_road_ahead, paved_fraction_ahead, sees_road_straight_ahead,
)
from uavpatrol.policy.road_edges import EdgeRefinementConfig, refine_prediction

CONFIG = RoadAheadConfig()
GREEN, GREY = (60, 140, 40), (90, 90, 90)   # BGR
LEFT_ONLY = Mixture(np.array([1.0]), np.array([0.6]), 0.05)   # the network sees only a branch 54 deg left


def frame_with(paved_rows: slice = slice(0, 0), paved_cols: slice = slice(0, 0)) -> np.ndarray:
    """A 400 x 225 green frame with a grey rectangle."""
    frame = np.empty((225, 400, 3), np.uint8)
    frame[:] = GREEN
    frame[paved_rows, paved_cols] = GREY
    return frame


def test_paved_fraction_counts_grey_pixels_in_the_corridor_ahead():
    # the corridor: rows 0-111 (top edge to centre), columns 184-215 (0.08 x 400 about 200)
    assert paved_fraction_ahead(frame_with(), CONFIG) == 0.0
    assert paved_fraction_ahead(frame_with(slice(0, 225), slice(180, 220)), CONFIG) == 1.0   # a road straight on
    # a road crossing the view (rows 92-131): 20 of the corridor's 112 rows are paved
    assert paved_fraction_ahead(frame_with(slice(92, 132), slice(0, 400)), CONFIG) == pytest.approx(20 / 112)
    # half the corridor's width
    assert paved_fraction_ahead(frame_with(slice(0, 225), slice(200, 400)), CONFIG) == pytest.approx(0.5)
    # deep shadow is not pavement
    dark = frame_with()
    dark[:, 180:220] = (20, 20, 20)
    assert paved_fraction_ahead(dark, CONFIG) == 0.0


def test_pavement_beyond_a_gap_does_not_count():
    # a road's paved end cap at row 60, a grass strip (rows 50-59), a grey roof beyond (rows 0-49)
    cap = frame_with(slice(0, 225), slice(180, 220))
    cap[50:60] = GREEN
    assert paved_fraction_ahead(cap, CONFIG) == pytest.approx(52 / 112)   # rows 60-111 only
    # two green rows (shorter than the gap's 4 rows) do not end the road
    narrow = frame_with(slice(0, 225), slice(180, 220))
    narrow[58:60] = GREEN
    assert paved_fraction_ahead(narrow, CONFIG) == pytest.approx(110 / 112)
    # a row under a fifth paved is a gap row; one at a fifth or more is not
    sparse = frame_with(slice(0, 225), slice(180, 220))
    sparse[50:60, :187] = GREEN
    sparse[50:60, 193:] = GREEN                # 6 of the 32 corridor columns paved: 0.19
    assert paved_fraction_ahead(sparse, CONFIG) == pytest.approx(52 / 112)
    sparse[50:60, 186:187] = GREY              # 7 of 32: 0.22
    assert paved_fraction_ahead(sparse, CONFIG) == pytest.approx((102 + 10 * 7 / 32) / 112)


def test_a_lost_road_ahead_comes_back_only_where_the_frame_shows_pavement():
    road_on = frame_with(slice(0, 225), slice(180, 220))
    lost = Prediction(LEFT_ONLY, 0.1)
    checked = check_road_ahead(road_on, lost, CONFIG)
    assert checked.mixture.weights.tolist() == pytest.approx([0.6, 0.4])
    assert checked.mixture.means.tolist() == [0.6, 0.0]
    assert checked.translation == 0.1
    cands = candidates(checked.mixture, 0.3)
    assert [round(c.direction, 2) for c in cands] == [0.0, 0.61]
    assert choose_candidate(cands, None).direction == pytest.approx(0.0, abs=1e-9)   # straight on
    assert choose_candidate(cands, 0.6).direction == pytest.approx(0.606, abs=1e-3)  # an instruction's branch
    # a corner: the corridor runs into the field
    assert check_road_ahead(frame_with(slice(112, 225), slice(180, 220)), lost, CONFIG) is lost
    # the network sees the road ahead: nothing to add
    seen = Prediction(Mixture(np.array([0.5, 0.5]), np.array([0.05, 0.6]), 0.05), 0.0)
    assert sees_road_straight_ahead(seen.mixture, CONFIG)
    assert not sees_road_straight_ahead(LEFT_ONLY, CONFIG)
    assert check_road_ahead(road_on, seen, CONFIG) is seen
    assert check_road_ahead(road_on, lost, None) is lost


def test_the_refinement_runs_the_check_unless_it_is_off():
    road_on = frame_with(slice(0, 225), slice(180, 220))
    lost = Prediction(LEFT_ONLY, 0.0)
    assert len(refine_prediction(road_on, lost, EdgeRefinementConfig()).mixture.weights) == 2
    assert refine_prediction(road_on, lost, EdgeRefinementConfig(road_ahead=None)) is lost
    assert refine_prediction(road_on, lost, None) is lost


@pytest.mark.parametrize("seed,x_m,y_m,yaw_deg,road_goes_on", [
    (979, 259.27, -115.86, 102.76, True),    # entering junction 43 of its patrol route, which goes straight across
    (927, -294.57, 395.6, -95.71, False),    # at the sharp left corner 76 m along its patrol route
    (814, 597.13, -672.67, -83.87, False),   # nearing a road's paved end cap, a grey roof beyond
])
def test_simulator_frames_at_a_junction_and_at_a_corner(seed, x_m, y_m, yaw_deg, road_goes_on):
    """Poses where the shipped network lost the road ahead (tuning worlds; docs/benchmarks.md, sessions 11
    and 22)."""
    from uavpatrol.sim.render import render_frame
    from uavpatrol.sim.world import load_world

    frame = render_frame(load_world(seed), CameraIntrinsics.from_hfov(400, 225, 70.0),
                         CameraPose(x_m, y_m, 60.0, math.radians(yaw_deg)))
    fraction = paved_fraction_ahead(frame, CONFIG)
    assert (fraction >= CONFIG.min_fraction) is road_goes_on, fraction
    checked = check_road_ahead(frame, Prediction(LEFT_ONLY, 0.0), CONFIG)
    assert (len(checked.mixture.weights) == 2) is road_goes_on


def test_bad_config_and_bad_frames_are_refused():
    with pytest.raises(ValueError, match="weight"):
        RoadAheadConfig(weight=1.0)
    with pytest.raises(ValueError, match="gap_length_fraction"):
        RoadAheadConfig(gap_length_fraction=0.0)
    with pytest.raises(ValueError, match="gap_max_paved"):
        RoadAheadConfig(gap_max_paved=1.5)
    with pytest.raises(ValueError, match="min_fraction"):
        RoadAheadConfig(min_fraction=0.0)
    with pytest.raises(ValueError, match="uint8 BGR image"):
        paved_fraction_ahead(np.zeros((10, 10), np.uint8), CONFIG)
