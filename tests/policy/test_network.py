"""Mirror averaging and the flight's prediction: exact mixture arithmetic, and the shipped
network (ONNX Runtime) on simulator frames."""

import numpy as np
import pytest

from uavpatrol.geometry.camera import CameraIntrinsics, CameraPose
from uavpatrol.models.decode import Prediction
from uavpatrol.policy.network import flight_prediction, mirror_average
from uavpatrol.models.mixture import Mixture
from uavpatrol.models.predictor import Predictor
from uavpatrol.policy.road_edges import EdgeRefinementConfig, refine_prediction
from uavpatrol.models.shipped import shipped_model


def test_mirror_average_mirrors_the_second_opinion_and_halves_every_weight():
    a = Prediction(Mixture(np.array([0.5, 0.3, 0.2]), np.array([0.0, 0.4, -0.6]), 0.05), 0.1)
    b = Prediction(Mixture(np.array([0.6, 0.4, 0.0]), np.array([0.02, 0.5, -0.2]), 0.05), -0.3)
    m = mirror_average(a, b)
    assert m.mixture.weights.tolist() == [0.25, 0.15, 0.1, 0.3, 0.2, 0.0]
    assert m.mixture.means.tolist() == [0.0, 0.4, -0.6, -0.02, -0.5, 0.2]
    assert m.mixture.sigma == 0.05
    assert m.translation == pytest.approx(0.2)   # (0.1 - (-0.3)) / 2
    # DroNet: no translation on either side
    no_t = mirror_average(Prediction(a.mixture, None), Prediction(b.mixture, None))
    assert no_t.translation is None


def test_mirror_average_refuses_predictions_that_do_not_match():
    a = Prediction(Mixture(np.array([1.0]), np.array([0.0]), 0.05), 0.0)
    with pytest.raises(ValueError, match="sigma"):
        mirror_average(a, Prediction(Mixture(np.array([1.0]), np.array([0.0]), 0.1), 0.0))
    with pytest.raises(ValueError, match="translation"):
        mirror_average(a, Prediction(a.mixture, None))


@pytest.fixture(scope="module")
def predictor():
    return Predictor.load(shipped_model(), intra_op_threads=1)


@pytest.fixture(scope="module")
def junction_frame():
    from uavpatrol.sim.render import render_frame
    from uavpatrol.sim.world import load_world

    # tuning world 979 before a junction
    return render_frame(load_world(979), CameraIntrinsics.from_hfov(400, 225, 70.0),
                        CameraPose(259.27, -115.86, 60.0, np.radians(102.76)))


def test_a_mirror_symmetric_frame_gets_a_mirror_symmetric_answer(predictor):
    frame = np.full((225, 400, 3), (60, 140, 40), np.uint8)
    frame[:, 180:220] = (90, 90, 90)   # a grey road straight up the middle
    config = EdgeRefinementConfig()
    p = flight_prediction(predictor, frame, config)
    # without refinement the mixture is the network's three components and their mirror images
    raw = flight_prediction(predictor, frame, EdgeRefinementConfig(max_direction=0.0))
    w, m = raw.mixture.weights, raw.mixture.means
    assert len(w) == 6
    np.testing.assert_allclose(w[:3], w[3:], atol=1e-6)
    np.testing.assert_allclose(m[:3], -m[3:], atol=1e-6)
    assert raw.translation == pytest.approx(0.0, abs=1e-6)
    assert p.translation == raw.translation


def test_the_flight_prediction_is_the_network_on_the_frame_and_on_its_mirror_image(predictor, junction_frame):
    config = EdgeRefinementConfig()
    got = flight_prediction(predictor, junction_frame, config)
    own = predictor.predict_frames([junction_frame])[0]
    mirrored = predictor.predict_frames([np.ascontiguousarray(junction_frame[:, ::-1])])[0]
    want = refine_prediction(junction_frame, mirror_average(own, mirrored), config)
    np.testing.assert_allclose(got.mixture.weights, want.mixture.weights, atol=1e-4)
    np.testing.assert_allclose(got.mixture.means, want.mixture.means, atol=1e-4)
    assert got.translation == pytest.approx(want.translation, abs=1e-4)
    # off: one network run, then the same refinement
    single = flight_prediction(predictor, junction_frame, EdgeRefinementConfig(mirror_average=False))
    assert len(single.mixture.weights) < len(got.mixture.weights)
    direct = refine_prediction(junction_frame, own, EdgeRefinementConfig(mirror_average=False))
    np.testing.assert_array_equal(single.mixture.means, direct.mixture.means)
    # None: the network alone, exactly
    alone = flight_prediction(predictor, junction_frame, None)
    np.testing.assert_array_equal(alone.mixture.means, own.mixture.means)
    assert alone.translation == own.translation
