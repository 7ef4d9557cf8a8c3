"""Raw network outputs -> :class:`Prediction`. Pure numpy, shared by PyTorch and ONNX Runtime.

Which decoding applies follows from the output names:

* ``mixture_logits`` (B, n) and ``mixture_means`` (B, n) [+ ``translation`` (B,)]:
  weights = softmax(logits), means as given, the model's fixed sigma.
* ``direction_logits`` (B, 3) and ``translation_logits`` (B, 3) (TrailNet): class
  probabilities p; direction = (p[2] - p[0]) * direction_scale as a one-component
  mixture of weight 1, translation = (p[2] - p[0]) * translation_scale (class 2 is the
  positive side of our convention, see :mod:`uavpatrol.models.trailnet`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from uavpatrol.models.mixture import DEFAULT_SIGMA, Mixture, softmax


@dataclass(frozen=True)
class Prediction:
    """One view's answer: the direction distribution and the translation (None if the
    model has no translation output). Directions/translation follow geometry.conventions."""

    mixture: Mixture
    translation: float | None


@dataclass(frozen=True)
class DecodeSpec:
    """What decoding needs besides the outputs: the fixed sigma and TrailNet's scales."""

    sigma: float = DEFAULT_SIGMA
    direction_scale: float = 0.5
    translation_scale: float = 0.2

    def __post_init__(self):
        if not self.sigma > 0:
            raise ValueError(f"sigma must be positive, got {self.sigma}")

    @classmethod
    def from_model_args(cls, args: Mapping) -> DecodeSpec:
        """From a model's build arguments (``registry.model_args``); absent keys keep defaults."""
        keys = ("sigma", "direction_scale", "translation_scale")
        return cls(**{k: float(args[k]) for k in keys if k in args})


def decode(outputs: Mapping[str, np.ndarray], spec: DecodeSpec) -> list[Prediction]:
    """Decode a batch of raw outputs (numpy arrays, batch first) into B predictions.

    Raises ValueError when the output names match neither layout.
    """
    if "mixture_logits" in outputs and "mixture_means" in outputs:
        weights = softmax(np.asarray(outputs["mixture_logits"], np.float64), axis=1)
        means = np.asarray(outputs["mixture_means"], np.float64)
        translation = outputs.get("translation")
    elif "direction_logits" in outputs and "translation_logits" in outputs:
        p_dir = softmax(np.asarray(outputs["direction_logits"], np.float64), axis=1)
        p_tr = softmax(np.asarray(outputs["translation_logits"], np.float64), axis=1)
        means = ((p_dir[:, 2] - p_dir[:, 0]) * spec.direction_scale)[:, None]
        weights = np.ones_like(means)
        translation = (p_tr[:, 2] - p_tr[:, 0]) * spec.translation_scale
    else:
        raise ValueError(f"cannot decode outputs named {sorted(outputs)}")
    result = []
    for i in range(len(means)):
        t = None if translation is None else float(np.asarray(translation)[i])
        result.append(Prediction(Mixture(weights[i], means[i], spec.sigma), t))
    return result
