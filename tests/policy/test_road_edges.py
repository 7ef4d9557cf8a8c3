"""The road-edge refinement: synthetic roads at known angles, and a simulator frame at a known pose."""

import math

import cv2
import numpy as np
import pytest

from uavpatrol.geometry.camera import CameraIntrinsics, CameraPose
from uavpatrol.geometry.conventions import direction_from_angle, wrap_angle_rad
from uavpatrol.models.decode import Prediction
from uavpatrol.models.mixture import Mixture
from uavpatrol.policy.road_edges import (
    EdgeRefinementConfig, bin_centres, edge_orientation_histogram, refine_direction, refine_prediction,
)

CONFIG = EdgeRefinementConfig()


def road_image(angle_deg: float, width_px: int = 400, height_px: int = 225, road_px: float = 40.0) -> np.ndarray:
    """A grey road with a white centre line on green, through the image centre, at
    ``angle_deg`` from image-up (positive = leaning left at the top); edges anti-aliased
    over one pixel from each pixel's exact distance to the centre line."""
    a = math.radians(angle_deg)
    rows, cols = np.mgrid[0:height_px, 0:width_px].astype(float)
    # Unit normal of the road's direction (-sin a, -cos a) in image (u, v) coordinates.
    distance = np.abs((cols - (width_px - 1) / 2.0) * math.cos(a) - (rows - (height_px - 1) / 2.0) * math.sin(a))
    road = np.clip(road_px / 2.0 + 0.5 - distance, 0.0, 1.0)[..., None]
    line = np.clip(1.5 - distance, 0.0, 1.0)[..., None]
    green, grey, white = np.array([40, 140, 60.0]), np.array([90, 90, 90.0]), np.array([235, 235, 235.0])
    image = green * (1 - road) + grey * road
    image = image * (1 - line) + white * line
    return np.round(image).astype(np.uint8)


def test_bin_centres_cover_minus_one_to_one():
    centres = bin_centres(4)
    assert centres.tolist() == [-0.75, -0.25, 0.25, 0.75]


@pytest.mark.parametrize("angle_deg", [-7.0, 0.0, 3.5, 7.0])
def test_a_straight_road_peaks_at_its_angle(angle_deg):
    hist = edge_orientation_histogram(road_image(angle_deg), CONFIG)
    truth = angle_deg / 90.0
    # A network's guess 3.5 deg off, on either side, is moved onto the road to within 0.3 deg.
    refined = refine_direction(hist, truth + 3.5 / 90.0, CONFIG)
    assert refined == pytest.approx(truth, abs=0.3 / 90.0)
    assert refine_direction(hist, truth - 3.5 / 90.0, CONFIG) == pytest.approx(refined, abs=1e-12)


def test_an_edge_and_its_reverse_fall_in_one_bin():
    image = road_image(7.0)
    assert np.allclose(edge_orientation_histogram(image, CONFIG),
                       edge_orientation_histogram(image[::-1, ::-1], CONFIG))


def test_gate_and_straight_only():
    hist = edge_orientation_histogram(road_image(0.0), CONFIG)
    # Farther than the 10 deg gate from the road: nothing to snap to.
    wide = EdgeRefinementConfig(max_direction=1.0)
    assert refine_direction(hist, 15.0 / 90.0, wide) is None
    # A bend or a branch (|direction| > max_direction = 0.12) is the network's alone.
    assert refine_direction(hist, 0.13, CONFIG) is None
    assert refine_direction(hist, 0.11, CONFIG) == pytest.approx(0.0, abs=0.3 / 90.0)


def test_no_dominant_orientation_keeps_the_network():
    noise = np.random.default_rng(0).integers(0, 256, (225, 400, 3), dtype=np.uint8)
    prediction = Prediction(Mixture(np.array([0.7, 0.2, 0.1]), np.array([0.05, -0.5, 0.5]), 0.05), 0.1)
    assert refine_prediction(noise, prediction, CONFIG) is prediction
    flat = np.full((225, 400, 3), 128, np.uint8)
    assert refine_prediction(flat, prediction, CONFIG) is prediction


def test_only_near_straight_components_move():
    image = road_image(-6.0)
    prediction = Prediction(Mixture(np.array([0.6, 0.3, 0.1]), np.array([-0.02, 0.6, -0.6]), 0.05), -0.25)
    refined = refine_prediction(image, prediction, CONFIG)
    assert refined.mixture.means[0] == pytest.approx(-6.0 / 90.0, abs=0.3 / 90.0)
    assert refined.mixture.means[1:].tolist() == [0.6, -0.6]
    assert refined.mixture.weights.tolist() == [0.6, 0.3, 0.1]
    assert refined.mixture.sigma == 0.05 and refined.translation == -0.25
    # Without a translation output (DroNet) nothing corrects the offset the refinement
    # takes out of the direction, so such a prediction is left alone.
    no_translation = Prediction(prediction.mixture, None)
    assert refine_prediction(image, no_translation, CONFIG) is no_translation
    assert refine_prediction(image, prediction, None) is prediction  # no config: the network's own
    # the refinement off: the network's own
    assert refine_prediction(image, prediction, EdgeRefinementConfig(refine_edges=False)) is prediction


def straight_spot(roads):
    """A point on a road, 50 m from every junction, where the road is straight (heading within
    1 deg over +-30 m): (point (x, y) [m], road heading [rad])."""
    junctions = [roads.nodes[n] for n in roads.nodes if roads.degree(n) >= 3]
    for road in sorted(roads.roads, key=lambda r: -r.length_m):
        points = np.asarray(road.points_m, float)
        steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(steps)])
        for s in np.arange(40.0, arc[-1] - 40.0, 10.0):
            p = np.array([np.interp(s, arc, points[:, 0]), np.interp(s, arc, points[:, 1])])
            if any(np.linalg.norm(p - j) < 50.0 for j in junctions):
                continue
            heading = roads.nearest(p).heading_rad
            ahead = [p + d * np.array([math.cos(heading), math.sin(heading)]) for d in (-30.0, 30.0)]
            if all(abs(float(wrap_angle_rad(2 * (roads.nearest(q).heading_rad - heading)))) < math.radians(2)
                   for q in ahead):
                return p, heading
    raise AssertionError("world 7 has no straight road stretch")


def test_a_simulator_frame_gives_the_road_heading():
    """World 7 rendered 6 deg off a long road's heading: the refinement recovers the truth
    that a mixture saying 'straight ahead' misses."""
    from uavpatrol.sim.render import render_frame
    from uavpatrol.sim.world import load_world

    world = load_world(7)
    roads = world.roads
    centre, heading = straight_spot(roads)
    intrinsics = CameraIntrinsics.from_hfov(400, 225, 70.0)
    errors = []
    for yaw_offset_deg in (-6.0, 6.0):
        pose = CameraPose(float(centre[0]), float(centre[1]), 60.0, heading + math.radians(yaw_offset_deg))
        frame = render_frame(world, intrinsics, pose)
        truth = float(direction_from_angle(wrap_angle_rad(roads.nearest(centre).heading_rad - pose.yaw_rad)))
        assert truth == pytest.approx(-yaw_offset_deg / 90.0, abs=1.5 / 90.0)
        straight = Prediction(Mixture(np.array([1.0]), np.array([0.0]), 0.05), 0.0)
        refined = refine_prediction(frame, straight, CONFIG).mixture.means[0]
        errors.append(abs(refined - truth) * 90.0)
    assert max(errors) < 1.0, errors


def test_bad_config_and_bad_frames_are_refused():
    with pytest.raises(ValueError, match="gate_rad"):
        EdgeRefinementConfig(gate_rad=0.0)
    with pytest.raises(ValueError, match="min_peak_ratio"):
        EdgeRefinementConfig(min_peak_ratio=0.5)
    with pytest.raises(ValueError, match="image"):
        edge_orientation_histogram(np.zeros((1, 5, 3), np.uint8), CONFIG)


def test_the_patrol_policy_refines_the_shipped_network_on_a_straight_road():
    """The shipped network through ModelPolicy (the patrols' and the runtime's), with and without the refinement,
    on world 7 flown 5 deg off a straight road's heading (one network run: the mirror
    averaging has its own tests in test_flight_prediction.py)."""
    import dataclasses

    from uavpatrol.models.shipped import DEFAULT_MODEL
    from uavpatrol.models.predictor import Predictor
    from uavpatrol.policy.network import ModelPolicy
    from uavpatrol.sim.render import render_frame
    from uavpatrol.sim.world import load_world

    world = load_world(7)
    centre, heading = straight_spot(world.roads)
    pose = CameraPose(float(centre[0]), float(centre[1]), 60.0, heading - math.radians(5.0))
    frame = render_frame(world, CameraIntrinsics.from_hfov(400, 225, 70.0), pose)
    predictor = Predictor.load(DEFAULT_MODEL, intra_op_threads=1)
    raw = ModelPolicy(predictor, edges=None).predict(frame, pose)
    refined = ModelPolicy(predictor, edges=dataclasses.replace(CONFIG, mirror_average=False)).predict(frame, pose)
    truth = 5.0 / 90.0
    near = np.abs(raw.mixture.means) <= CONFIG.max_direction
    assert near.any()
    assert np.all(np.abs(refined.mixture.means[near] - truth) < 1.0 / 90.0)
    assert refined.mixture.means[~near].tolist() == raw.mixture.means[~near].tolist()
    assert refined.translation == raw.translation
