import numpy as np
import pytest
import torch

from uavpatrol.errors import UserError
from uavpatrol.models import registry
from uavpatrol.models.onnx_export import export_onnx, parity_max_diff
from uavpatrol.models.predictor import Predictor

torch.set_num_threads(1)
SMALL = {"uavpatrolnet": dict(head_channels=16, direction_hidden=(64, 32), translation_hidden=64),
         "dronet": {}, "trailnet": {}, "resnet6": dict(hidden=(64, 32))}


@pytest.mark.parametrize("name", registry.model_names())
def test_onnx_runtime_agrees_with_pytorch(tmp_path, name):
    torch.manual_seed(0)
    model = registry.build(name, **SMALL[name]).eval()
    path = export_onnx(model, tmp_path / "m.onnx")
    assert parity_max_diff(model, path, batch=3) < 1e-4
    frames = list(np.random.default_rng(0).integers(0, 256, (2, 270, 480, 3), dtype=np.uint8))
    onnx_preds = Predictor.load(path, intra_op_threads=1).predict_frames(frames)
    torch_preds = Predictor.from_model(model).predict_frames(frames)
    for a, b in zip(onnx_preds, torch_preds):
        np.testing.assert_allclose(a.mixture.means, b.mixture.means, atol=1e-4)
        np.testing.assert_allclose(a.mixture.weights, b.mixture.weights, atol=1e-4)
        assert (a.translation is None) == (b.translation is None)
        if a.translation is not None:
            assert abs(a.translation - b.translation) < 1e-4


def test_foreign_files_are_refused_with_their_name(tmp_path):
    bad = tmp_path / "model.onnx"
    bad.write_bytes(b"junk")
    with pytest.raises(UserError, match="model.onnx is not a loadable ONNX model"):
        Predictor.load(bad)
    pt = tmp_path / "weights.pt"
    torch.save({"some": torch.zeros(1)}, pt)
    with pytest.raises(UserError, match="weights.pt is not a uavpatrol checkpoint"):
        Predictor.load(pt)
    with pytest.raises(UserError, match="has no best.pt"):
        Predictor.load(tmp_path)
