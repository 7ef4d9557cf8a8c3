"""Export a model to ONNX: input ``view`` (B, 3, 100, 400), the raw outputs by name,
dynamic batch axis, the build arguments in the file's metadata."""

from __future__ import annotations

import json
from pathlib import Path

import torch
from torch import nn

from uavpatrol.data.preprocess import INPUT_SHAPE
from uavpatrol.fileio import atomic_write_bytes
from uavpatrol.models import registry
from uavpatrol.models.onnx_predictor import INPUT_NAME, METADATA_KEY

OPSET = 17


def output_names(model: nn.Module) -> list[str]:
    with torch.no_grad():
        return list(model.eval()(torch.zeros(1, *INPUT_SHAPE)))


def export_onnx(model: nn.Module, path, extra_metadata: dict | None = None) -> Path:
    """Write ``model`` (put in eval mode) to ``path`` as ONNX (opset 17), atomically.

    The metadata entry ``uavpatrol`` holds JSON: model_name, model_args, plus
    ``extra_metadata`` (e.g. the source run and its data statistics).
    """
    import onnx

    model = model.eval()
    names = output_names(model)
    path = Path(path)
    tmp = path.with_name(f".{path.name}.export-tmp.onnx")
    try:
        torch.onnx.export(
            model, (torch.zeros(1, *INPUT_SHAPE),), str(tmp), input_names=[INPUT_NAME], output_names=names,
            dynamic_axes={INPUT_NAME: {0: "batch"}, **{n: {0: "batch"} for n in names}},
            opset_version=OPSET, dynamo=False, do_constant_folding=True,
        )
        proto = onnx.load(str(tmp))
    finally:
        if tmp.exists():
            tmp.unlink()
    metadata = {"model_name": registry.model_name(model), "model_args": registry.model_args(model),
                **(extra_metadata or {})}
    entry = proto.metadata_props.add()
    entry.key = METADATA_KEY
    entry.value = json.dumps(metadata, sort_keys=True)
    return atomic_write_bytes(path, proto.SerializeToString())
