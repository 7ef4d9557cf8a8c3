import math

import numpy as np
import torch

from uavpatrol.models.mixture_loss import masked_mixture_nll, mixture_nll
from uavpatrol.training.losses import LossConfig, MixtureLoss, TrailNetLoss, bin_labels


def reference_nll(logits, means, target, sigma):
    """-log sum_k softmax(logits)_k N(target; means_k, sigma^2), plain numpy float64."""
    out = []
    for lg, mu, d in zip(logits, means, target):
        phi = np.exp(lg - lg.max())
        phi /= phi.sum()
        density = np.sum(phi * np.exp(-((d - mu) ** 2) / (2 * sigma**2)) / (sigma * math.sqrt(2 * math.pi)))
        out.append(-math.log(density))
    return np.array(out)


def test_nll_equals_reference():
    rng = np.random.default_rng(0)
    logits, means = rng.normal(size=(6, 3)), np.tanh(rng.normal(size=(6, 3)))
    target = means[:, 0] + rng.normal(0, 0.05, 6)
    got = mixture_nll(torch.tensor(logits), torch.tensor(means), torch.tensor(target), 0.05).numpy()
    np.testing.assert_allclose(got, reference_nll(logits, means, target, 0.05), rtol=0, atol=1e-6)


def test_translation_only_sample_adds_nothing_to_direction_loss():
    rng = np.random.default_rng(1)
    logits = torch.tensor(rng.normal(size=(3, 3)), requires_grad=True)
    means = torch.tensor(np.tanh(rng.normal(size=(3, 3))), requires_grad=True)
    target = torch.tensor([0.1, float("nan"), -0.3])
    mask = torch.tensor([True, False, True])
    total, count = masked_mixture_nll(logits, means, target, mask, 0.05)
    total.backward()
    assert count.item() == 2
    assert torch.all(logits.grad[1] == 0) and torch.all(means.grad[1] == 0)
    assert torch.all(logits.grad[0] != 0)
    both = reference_nll(logits.detach().numpy()[[0, 2]], means.detach().numpy()[[0, 2]], [0.1, -0.3], 0.05)
    assert abs(total.item() - both.sum()) < 1e-6


def test_mixture_loss_is_direction_mean_plus_translation_mse():
    loss = MixtureLoss(0.05, LossConfig())
    out = {"mixture_logits": torch.zeros(2, 1), "mixture_means": torch.tensor([[0.0], [0.1]]),
           "translation": torch.tensor([0.5, -0.5])}
    terms = loss(out, torch.tensor([0.0, 0.0]), torch.tensor([True, False]), torch.tensor([0.3, -0.1]))
    expected_d = math.log(0.05 * math.sqrt(2 * math.pi))
    expected_t = (0.2**2 + 0.4**2) / 2
    assert abs(terms.loss.item() - (expected_d + expected_t)) < 1e-6


def test_trailnet_bins_and_opposite_penalty():
    assert bin_labels(torch.tensor([-0.5, -0.33, 0.0, 0.34]), 0.33).tolist() == [0, 1, 1, 2]
    loss = TrailNetLoss(0.33, 0.1, LossConfig(trailnet_entropy_weight=0.0, trailnet_opposite_weight=1.0))
    logits = torch.log(torch.tensor([[0.2, 0.3, 0.5]]))
    out = {"direction_logits": logits, "translation_logits": logits}
    terms = loss(out, torch.tensor([-0.5]), torch.tensor([True]), torch.tensor([0.0]))
    # direction: label class 0 -> CE -log 0.2 + p[2]; translation: class 1 -> -log 0.3, no penalty
    assert abs(terms.sums["direction"].item() - (-math.log(0.2) + 0.5)) < 1e-6
    assert abs(terms.sums["translation"].item() + math.log(0.3)) < 1e-6


def test_direction_only_sample_adds_nothing_to_translation_loss():
    loss = MixtureLoss(0.05, LossConfig())
    predicted = torch.tensor([0.5, -0.5, 0.9], requires_grad=True)
    out = {"mixture_logits": torch.zeros(3, 1), "mixture_means": torch.zeros(3, 1), "translation": predicted}
    terms = loss(out, torch.zeros(3), torch.tensor([True, True, True]), torch.tensor([0.3, 0.0, -0.1]),
                 torch.tensor([True, False, True]))
    assert terms.counts["translation"].item() == 2
    assert abs(terms.sums["translation"].item() - (0.2**2 + 1.0**2)) < 1e-6
    terms.loss.backward()
    assert predicted.grad[1].item() == 0.0 and predicted.grad[0].item() != 0.0
    trail = TrailNetLoss(0.33, 0.1, LossConfig())
    logits = torch.zeros(2, 3)
    t = trail({"direction_logits": logits, "translation_logits": logits}, torch.zeros(2), torch.tensor([True, True]),
              torch.tensor([0.5, 0.0]), torch.tensor([False, True]))
    assert t.counts["translation"].item() == 1


def test_set_nll_is_the_weighted_mean_over_targets_and_the_plain_nll_for_one():
    from uavpatrol.models.mixture_loss import masked_set_nll

    rng = np.random.default_rng(4)
    logits, means = torch.tensor(rng.normal(size=(3, 3))), torch.tensor(np.tanh(rng.normal(size=(3, 3))))
    one = torch.tensor([[0.1], [float("nan")], [-0.3]])
    mask = torch.tensor([[True], [False], [True]])
    assert torch.allclose(torch.stack(masked_set_nll(logits, means, one, mask.double(), 0.05)),
                          torch.stack(masked_mixture_nll(logits, means, one[:, 0], mask[:, 0], 0.05)), atol=1e-12)
    targets = torch.tensor([[0.1, 0.7, float("nan")], [float("nan")] * 3, [-0.3, 0.2, -0.9]])
    weights = torch.tensor([[1.0, 0.5, 0.0], [0.0] * 3, [1.0, 1.0, 1.0]])
    total, count = masked_set_nll(logits, means, targets, weights, 0.05)
    lg, mu = logits.numpy(), means.numpy()
    first = reference_nll(lg[[0, 0]], mu[[0, 0]], [0.1, 0.7], 0.05) @ [1.0, 0.5] / 1.5
    third = reference_nll(lg[[2, 2, 2]], mu[[2, 2, 2]], [-0.3, 0.2, -0.9], 0.05).mean()
    assert count.item() == 2 and abs(total.item() - (first + third)) < 1e-6


def test_branches_give_every_road_its_share_of_the_weight():
    """Two components on two branches: weights 1 : 0.8 (the label's road : the other) are the optimum
    (zero gradient); the branch on the label's road is the label, not a second target."""
    loss = MixtureLoss(0.05, LossConfig())
    logits = torch.log(torch.tensor([[0.8, 1.0]])).requires_grad_()
    out = {"mixture_logits": logits, "mixture_means": torch.tensor([[-0.5, 0.5]]), "translation": torch.zeros(1)}
    branches = torch.tensor([[-0.5, 0.55, 0.0]])
    has_branch = torch.tensor([[True, True, False]])
    terms = loss(out, torch.tensor([0.5]), torch.tensor([True]), torch.zeros(1), None, branches, has_branch)
    expected = -(math.log(1 / 1.8) + 0.8 * math.log(0.8 / 1.8)) / 1.8 + math.log(0.05 * math.sqrt(2 * math.pi))
    assert abs(terms.sums["direction"].item() - expected) < 1e-6 and terms.counts["direction"].item() == 1
    terms.loss.backward()
    assert torch.allclose(logits.grad, torch.zeros(1, 2), atol=1e-7)
    logits.grad = None
    alone = loss(out, torch.tensor([0.5]), torch.tensor([True]), torch.zeros(1))  # the single label pulls to one side
    alone.loss.backward()
    assert logits.grad[0, 1] < 0 < logits.grad[0, 0]


def test_a_label_on_no_branch_stays_a_target_and_frames_without_branches_keep_the_old_loss():
    loss = MixtureLoss(0.05, LossConfig())
    rng = np.random.default_rng(5)
    lg, mu = rng.normal(size=(2, 3)), np.tanh(rng.normal(size=(2, 3)))
    out = {"mixture_logits": torch.tensor(lg), "mixture_means": torch.tensor(mu), "translation": torch.zeros(2)}
    branches = torch.tensor([[-1.0, 1.0], [0.0, 0.0]], dtype=torch.float64)
    has_branch = torch.tensor([[True, True], [False, False]])
    direction = torch.tensor([0.0, 0.3], dtype=torch.float64)
    terms = loss(out, direction, torch.tensor([True, True]), torch.zeros(2), None, branches, has_branch)
    expected = (reference_nll(lg[[0, 0, 0]], mu[[0, 0, 0]], [0.0, -1.0, 1.0], 0.05) @ [1.0, 0.8, 0.8] / 2.6
                + reference_nll(lg[[1]], mu[[1]], [0.3], 0.05)[0])
    assert abs(terms.sums["direction"].item() - expected) < 1e-6
    plain = loss(out, direction, torch.tensor([True, True]), torch.zeros(2), None, branches, torch.zeros(2, 2, dtype=bool))
    assert abs(plain.sums["direction"].item() - reference_nll(lg, mu, [0.0, 0.3], 0.05).sum()) < 1e-6
