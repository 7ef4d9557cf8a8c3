import numpy as np
import pytest
import torch

from uavpatrol.models import registry
from uavpatrol.models.decode import DecodeSpec, decode

torch.set_num_threads(1)

EXPECTED = {
    "uavpatrolnet": {"mixture_logits": (2, 3), "mixture_means": (2, 3), "translation": (2,)},
    "dronet": {"mixture_logits": (2, 1), "mixture_means": (2, 1)},
    "trailnet": {"direction_logits": (2, 3), "translation_logits": (2, 3)},
    "resnet6": {"mixture_logits": (2, 3), "mixture_means": (2, 3)},
}


@pytest.mark.parametrize("name", registry.model_names())
def test_output_shapes_and_decoding(name):
    torch.manual_seed(0)
    model = registry.build(name).eval()
    with torch.no_grad():
        out = model(torch.rand(2, 3, 100, 400))
    assert {k: tuple(v.shape) for k, v in out.items()} == EXPECTED[name]
    preds = decode({k: v.numpy() for k, v in out.items()}, DecodeSpec.from_model_args(registry.model_args(model)))
    assert len(preds) == 2
    for p in preds:
        assert np.all(np.abs(p.mixture.means) < 1) and p.mixture.weights.sum() == pytest.approx(1.0)
        assert (p.translation is None) == (name in ("dronet", "resnet6"))
    assert preds[0].mixture.sigma == 0.05


def test_build_rejects_unknown_arguments_and_rebuilds_from_json_lists():
    with pytest.raises(ValueError, match="no argument"):
        registry.build("uavpatrolnet", width=3)
    model = registry.build("uavpatrolnet", head_channels=8, direction_hidden=[32, 16], translation_hidden=32)
    assert model.config.direction_hidden == (32, 16)
    assert registry.model_args(model)["head_channels"] == 8


def test_trailnet_mapping_back_has_our_sign():
    # class 2 = direction > 0.33 (road turns LEFT) and translation > 0.1 (road lies RIGHT)
    out = {"direction_logits": np.array([[0.0, 0.0, 50.0], [50.0, 0.0, 0.0]]),
           "translation_logits": np.array([[0.0, 0.0, 50.0], [0.0, 50.0, 0.0]])}
    left, right = decode(out, DecodeSpec())
    assert left.mixture.means[0] == pytest.approx(0.5) and left.translation == pytest.approx(0.2)
    assert right.mixture.means[0] == pytest.approx(-0.5) and right.translation == pytest.approx(0.0)
    assert left.mixture.weights.tolist() == [1.0]


def test_dronet_is_colour_blind():
    torch.manual_seed(0)
    model = registry.build("dronet").eval()
    gray = torch.rand(1, 1, 100, 400).expand(1, 3, 100, 400)
    with torch.no_grad():
        a = model(gray)["mixture_means"]
        b = model(gray[:, [2, 1, 0]])["mixture_means"]
    assert torch.equal(a, b)
