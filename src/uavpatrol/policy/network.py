"""The prediction a flight acts on for one camera frame: the network's answer averaged with
its answer on the mirrored frame, then refined on the road edges and checked for road
ahead (:mod:`uavpatrol.policy.road_edges`). One function, used by the simulator patrols,
the runtime's policy and ``uavpatrol bench control``; :class:`ModelPolicy` is that function
as the policy both the simulator patrols and the flight runtime fly.

Mirror averaging: the network was trained with left-right flips (``data.augment.flip``:
direction -> -direction, translation -> -translation), so the mirrored frame is as
valid an input as the frame itself; its answer, mirrored back, is a second opinion whose
errors are partly independent of the first. :func:`mirror_average` keeps both opinions'
components at half weight (a mixture of six for the shipped three-component network) and
averages the translations. Tuning worlds 900-979, three GPS-noise draws (240 patrols):
209 completed against 205 without, direction score 95.43 % against 95.03 %, translation
96.70 % against 95.90 %; it costs a second network run per frame (batched with the first).
"""

from __future__ import annotations

import numpy as np

from uavpatrol.data.preprocess import preprocess_frames
from uavpatrol.models.decode import Prediction
from uavpatrol.models.mixture import Mixture
from uavpatrol.policy.road_edges import EdgeRefinementConfig, refine_prediction


def mirror_average(prediction: Prediction, mirrored: Prediction) -> Prediction:
    """``prediction`` averaged with ``mirrored`` (the answer on the left-right mirrored frame,
    in the mirrored frame's own convention): the mirrored answer's means and translation
    change sign, every component keeps half its weight, the translations are averaged.
    ValueError when the two mixtures have different sigmas or only one has a translation."""
    a, b = prediction.mixture, mirrored.mixture
    if a.sigma != b.sigma:
        raise ValueError(f"cannot average mixtures with sigma {a.sigma} and {b.sigma}")
    if (prediction.translation is None) != (mirrored.translation is None):
        raise ValueError("cannot average a prediction with a translation and one without")
    mixture = Mixture(np.concatenate([0.5 * a.weights, 0.5 * b.weights]), np.concatenate([a.means, -b.means]), a.sigma)
    translation = None if prediction.translation is None else 0.5 * (prediction.translation - mirrored.translation)
    return Prediction(mixture, translation)


def flight_prediction(predictor, frame_bgr: np.ndarray, config: EdgeRefinementConfig | None) -> Prediction:
    """What the controller gets for one BGR uint8 camera frame from ``predictor``
    (:class:`uavpatrol.models.predictor.Predictor`). ``config`` None: the network's own
    answer on the frame alone; otherwise mirror-averaged when ``config.mirror_average``,
    then :func:`refine_prediction`."""
    if config is not None and config.mirror_average:
        batch = preprocess_frames([frame_bgr])
        batch = np.concatenate([batch, batch[..., ::-1]], axis=0)
        prediction = mirror_average(*predictor.predict_batch(np.ascontiguousarray(batch)))
    else:
        prediction = predictor.predict_frames([frame_bgr])[0]
    return refine_prediction(frame_bgr, prediction, config)   # config None: unchanged


class ModelPolicy:
    """A trained network as a flight policy: :func:`flight_prediction` on each camera frame.

    ``predictor``: a :class:`uavpatrol.models.predictor.Predictor`; ``edges``: the road-edge
    refinement of its near-straight directions (:mod:`uavpatrol.policy.road_edges`), None
    for the network's own answer; ``name``: what reports call it (default: the model's
    name). The network sees only the image, so ``predict`` ignores the second argument
    (the camera pose in the simulator patrols, the telemetry in the flight runtime), which
    the oracle policies need.
    """

    def __init__(self, predictor, edges: EdgeRefinementConfig | None = None, name: str | None = None):
        self.predictor = predictor
        self.edges = edges
        self.name = name or predictor.model_name

    def predict(self, frame_bgr: np.ndarray, context=None) -> Prediction:
        return flight_prediction(self.predictor, frame_bgr, self.edges)
