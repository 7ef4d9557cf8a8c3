"""Export a model to ONNX: input ``view`` (B, 3, 100, 400), the raw outputs by name,
dynamic batch axis, the build arguments in the file's metadata."""

from __future__ import annotations

import json
import warnings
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
        # The TorchScript exporter is deprecated in favour of torch.export's, which needs
        # onnxscript (not a dependency); it still produces the same graph for these models.
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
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


PARITY_TOLERANCE = 1e-4


def parity_max_diff(model: nn.Module, onnx_path, batch: int = 4, seed: int = 0) -> float:
    """Largest |ONNX Runtime - PyTorch| over all raw outputs for random inputs in [0, 1]."""
    import numpy as np

    from uavpatrol.models.onnx_predictor import OnnxBackend

    x = np.random.default_rng(seed).random((batch, *INPUT_SHAPE), dtype=np.float32)
    with torch.no_grad():
        expected = {k: v.numpy() for k, v in model.eval()(torch.from_numpy(x)).items()}
    got = OnnxBackend(onnx_path)(x)
    return max(float(np.abs(got[k] - expected[k]).max()) for k in expected)


def export_checkpoint(checkpoint_path: Path, onnx_path: Path) -> tuple[Path, Path, float]:
    """Export a RUN folder's best.pt (or a .pt) to ``onnx_path`` plus a model card
    ``onnx_path.with_suffix('.json')``; returns (onnx, card, parity max diff).

    Raises UserError for a foreign checkpoint, or if ONNX Runtime disagrees with PyTorch
    by more than 1e-4.
    """
    from uavpatrol.errors import UserError
    from uavpatrol.fileio import atomic_write_json
    from uavpatrol.models.checkpoint import model_from_checkpoint, read_checkpoint, resolve_checkpoint_path

    if onnx_path.suffix != ".onnx":
        raise UserError(f"--out {onnx_path} must end in .onnx")
    source = resolve_checkpoint_path(checkpoint_path)
    ckpt = read_checkpoint(source)
    model = model_from_checkpoint(ckpt, source)
    training = {"source": str(source), "epoch": ckpt["epoch"], "best_val_loss": ckpt["best_val_loss"],
                "best_epoch": ckpt["best_epoch"]}
    export_onnx(model, onnx_path, {"training": training})
    max_diff = parity_max_diff(model, onnx_path)
    if max_diff > PARITY_TOLERANCE:
        onnx_path.unlink()
        raise UserError(f"ONNX Runtime disagrees with PyTorch by {max_diff:.2e} (> {PARITY_TOLERANCE}) for "
                        f"{source}; the export was removed, please report this model")
    card = {"model_name": ckpt["model_name"], "model_args": ckpt["model_args"], "onnx": onnx_path.name,
            "training": training, "training_config": ckpt["config"], "data_stats": ckpt["data_stats"],
            "onnx_parity_max_abs_diff": max_diff}
    card_path = atomic_write_json(onnx_path.with_suffix(".json"), card)
    return onnx_path, card_path, max_diff
