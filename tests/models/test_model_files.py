"""Model files that carry uavpatrol's metadata but do not answer as its networks: a one-line
error naming the file at load (not a traceback at the first frame), and `predict` never
prints NaN (not JSON)."""
import json

import cv2
import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper

from uavpatrol.cli.main import main
from uavpatrol.errors import UserError
from uavpatrol.models.onnx_predictor import INPUT_NAME, METADATA_KEY
from uavpatrol.models.predictor import Predictor


def onnx_model(path, outputs: dict, nodes: list):
    """An ONNX file reading the (B, 3, 100, 400) view, with ``outputs`` (name -> rank) made by ``nodes``."""
    view = helper.make_tensor_value_info(INPUT_NAME, TensorProto.FLOAT, ["B", 3, 100, 400])
    outs = [helper.make_tensor_value_info(name, TensorProto.FLOAT, None) for name in outputs]
    graph = helper.make_graph(nodes, "foreign", [view], outs)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])
    helper.set_model_props(model, {METADATA_KEY: json.dumps({"model_name": "uavpatrolnet", "model_args": {}})})
    onnx.save(model, str(path))
    return path


def per_channel(name):  # (B, 3)
    return helper.make_node("ReduceMean", [INPUT_NAME], [name], axes=[2, 3], keepdims=0)


def test_wrong_output_shapes_or_names_are_one_line_errors(tmp_path):
    shapes = onnx_model(tmp_path / "shapes.onnx", {"mixture_logits": 2, "mixture_means": 4},
                        [per_channel("mixture_logits"),
                         helper.make_node("ReduceMean", [INPUT_NAME], ["mixture_means"], axes=[1], keepdims=1)])
    names = onnx_model(tmp_path / "names.onnx", {"logits": 2}, [per_channel("logits")])
    for path, says in ((shapes, "ValueError"), (names, "cannot decode outputs named ['logits']")):
        with pytest.raises(UserError) as refused:
            Predictor.load(path)
        message = str(refused.value)
        assert "\n" not in message and str(path) in message and says in message
        assert message.endswith("give a RUN folder, .pt or .onnx that `uavpatrol train` or `uavpatrol export` wrote")


def test_predict_never_prints_nan(tmp_path, capsys):
    zero = helper.make_tensor("zero", TensorProto.FLOAT, [], [0.0])
    nan = onnx_model(tmp_path / "nan.onnx", {"mixture_logits": 2, "mixture_means": 2},
                     [per_channel("c"), helper.make_node("Constant", [], ["zero"], value=zero),
                      helper.make_node("Div", ["c", "zero"], ["mixture_logits"]),  # 0 / 0 and x / 0
                      helper.make_node("Div", ["c", "zero"], ["mixture_means"])])
    image = tmp_path / "frame.png"
    cv2.imwrite(str(image), np.full((540, 960, 3), 90, np.uint8))
    assert main(["predict", str(image), "--model", str(nan)]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.strip() == (f"uavpatrol: error: the model answered {image} with non-finite numbers (NaN or infinity), "
                           "which JSON cannot hold; retrain or re-export the model")
