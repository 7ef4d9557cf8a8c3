"""Mixture negative log-likelihood (torch) for fixed-sigma Gaussian mixtures, masked.

For a label d and components (phi_k = softmax(logits)_k, mu_k, sigma):

    nll(d) = -log sum_k phi_k N(d; mu_k, sigma^2)
           = -logsumexp_k(log phi_k - (d - mu_k)^2 / (2 sigma^2)) + log(sigma sqrt(2 pi))

Samples without a direction label (mask false; their label may be NaN) contribute
nothing, not even a gradient: their label is replaced before any arithmetic and their
term is multiplied by an exact zero. (The authors' loss was not masked: a bug.)

A sample may carry several targets (every branch at a junction ahead, besides the walker's
label), with weights w_j: :func:`masked_set_nll` gives it their weighted mean NLL,

    nll_set = sum_j w_j nll(d_j) / sum_j w_j

whose minimum over the component weights, for well-separated targets, puts w_j / sum w of
the weight on a component at each one: every branch gets a component. With one target it
is ``nll``.
"""

from __future__ import annotations

import math

import torch


def mixture_nll(logits: torch.Tensor, means: torch.Tensor, target: torch.Tensor, sigma: float) -> torch.Tensor:
    """Per-sample NLL (B,) of ``target`` (B,) under mixtures ``logits``/``means`` (B, n)."""
    log_phi = torch.log_softmax(logits, dim=1)
    z = (target[:, None] - means) / sigma
    return -torch.logsumexp(log_phi - 0.5 * z * z, dim=1) + math.log(sigma * math.sqrt(2 * math.pi))


def masked_mixture_nll(logits: torch.Tensor, means: torch.Tensor, target: torch.Tensor, mask: torch.Tensor,
                       sigma: float) -> tuple[torch.Tensor, torch.Tensor]:
    """(sum of NLL over masked-in samples, their count) — both scalars.

    ``mask`` (B,) bool: True where the sample carries a direction label.
    """
    safe_target = torch.where(mask, target, torch.zeros_like(target))
    per_sample = mixture_nll(logits, means, safe_target, sigma)
    weight = mask.to(per_sample.dtype)
    return (per_sample * weight).sum(), weight.sum()


def masked_set_nll(logits: torch.Tensor, means: torch.Tensor, targets: torch.Tensor, weights: torch.Tensor,
                   sigma: float) -> tuple[torch.Tensor, torch.Tensor]:
    """(sum over samples of the weighted mean NLL of their targets, the number of samples with one) — scalars.

    ``targets`` (B, K), ``weights`` (B, K) >= 0: 0 where a target is absent (it may be NaN there and
    gets no gradient). A sample whose weights are all 0 contributes nothing.
    """
    given = weights > 0
    safe = torch.where(given, targets, torch.zeros_like(targets))
    log_phi = torch.log_softmax(logits, dim=1)[:, None, :]
    z = (safe[:, :, None] - means[:, None, :]) / sigma
    nll = -torch.logsumexp(log_phi - 0.5 * z * z, dim=2) + math.log(sigma * math.sqrt(2 * math.pi))
    weight = torch.where(given, weights, torch.zeros_like(weights)).to(nll.dtype)
    total = weight.sum(dim=1)
    per_sample = (nll * weight).sum(dim=1) / total.clamp(min=1e-12)
    has = (total > 0).to(nll.dtype)
    return (per_sample * has).sum(), has.sum()
