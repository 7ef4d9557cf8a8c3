"""Mixture of Gaussians over the normalised road direction: density, candidates. Pure numpy.

The Direction-Net predicts ``n`` components, each a weight ``phi_i`` (softmax of a
logit), a mean ``mu_i`` in (-1, 1) (tanh) and a fixed standard deviation ``sigma``.

The *relative density* used for candidates is ``sum_i phi_i exp(-(x - mu_i)^2 / (2 sigma^2))``:
the mixture density scaled so that one component carrying all the weight peaks at
exactly 1.0. Thresholds (0.3 in flight, 0.6 in the paper's evaluation) are on that scale,
so a road direction is a candidate when enough weight supports it, whatever sigma is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

DEFAULT_SIGMA = 0.05
GRID_POINTS = 100


@dataclass(frozen=True)
class Mixture:
    """One predicted direction distribution: ``weights`` and ``means`` of shape (n,)."""

    weights: np.ndarray
    means: np.ndarray
    sigma: float = DEFAULT_SIGMA

    def __post_init__(self):
        w = np.asarray(self.weights, float)
        m = np.asarray(self.means, float)
        if w.shape != m.shape or w.ndim != 1:
            raise ValueError(f"weights {w.shape} and means {m.shape} must be vectors of one length")
        if not self.sigma > 0:
            raise ValueError(f"sigma must be positive, got {self.sigma}")
        object.__setattr__(self, "weights", w)
        object.__setattr__(self, "means", m)

    def to_dict(self) -> dict:
        return {"weights": self.weights.tolist(), "means": self.means.tolist(), "sigma": self.sigma}


def softmax(logits, axis: int = -1) -> np.ndarray:
    z = np.asarray(logits, float)
    z = z - z.max(axis=axis, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=axis, keepdims=True)


def direction_grid(points: int = GRID_POINTS) -> np.ndarray:
    """``points`` evenly spaced directions covering [-1, 1], ends included."""
    return np.linspace(-1.0, 1.0, points)


def relative_density(mixture: Mixture, directions) -> np.ndarray:
    """Relative density (peak of a lone unit-weight component = 1) at ``directions``."""
    x = np.asarray(directions, float)[..., None]
    return np.sum(mixture.weights * np.exp(-((x - mixture.means) ** 2) / (2 * mixture.sigma**2)), axis=-1)


def probability_density(mixture: Mixture, directions) -> np.ndarray:
    """The mixture's probability density at ``directions`` (integrates to ~1 over the line)."""
    return relative_density(mixture, directions) / (mixture.sigma * math.sqrt(2 * math.pi))


@dataclass(frozen=True)
class Candidate:
    """One accessible road direction: a run of grid points above the threshold."""

    direction: float
    """Midpoint of the run, normalised direction in [-1, 1]."""
    mean_density: float
    """Mean relative density over the run, in (threshold, ~1]."""
    start: float
    end: float


def candidates(mixture: Mixture, threshold: float, points: int = GRID_POINTS) -> list[Candidate]:
    """Every run of grid points whose relative density exceeds ``threshold``, left to right
    in grid order (most negative = rightmost direction first)."""
    grid = direction_grid(points)
    density = relative_density(mixture, grid)
    above = density > threshold
    result = []
    i = 0
    while i < points:
        if not above[i]:
            i += 1
            continue
        j = i
        while j + 1 < points and above[j + 1]:
            j += 1
        result.append(Candidate(
            direction=float((grid[i] + grid[j]) / 2), mean_density=float(density[i:j + 1].mean()),
            start=float(grid[i]), end=float(grid[j]),
        ))
        i = j + 1
    return result


def straightest(cands: list[Candidate]) -> Candidate | None:
    """The candidate closest to straight ahead (direction 0); None if there is none."""
    return min(cands, key=lambda c: abs(c.direction), default=None)
