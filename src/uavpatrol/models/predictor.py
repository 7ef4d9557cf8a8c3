"""Predictor: one object that turns camera frames or views into :class:`Prediction` s,
whatever the model file (a training RUN folder, a .pt checkpoint, an exported .onnx).

It always goes through :mod:`uavpatrol.data.preprocess` and :mod:`uavpatrol.models.decode`,
so PyTorch and ONNX Runtime answers differ only by floating-point rounding.

PyTorch is imported only for a ``.pt`` checkpoint or an in-memory model: an ``.onnx`` file
needs ONNX Runtime alone, so the runtime installs without the training extra.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from uavpatrol.data.preprocess import preprocess_frames, preprocess_views
from uavpatrol.errors import UserError
from uavpatrol.models.decode import DecodeSpec, Prediction, decode
from uavpatrol.models.onnx_predictor import OnnxBackend

__all__ = ["Predictor", "Prediction"]

TRAINING_EXTRA = "pip install 'uavpatrol[train]'"
"""How to add PyTorch, ONNX and TensorBoard to a runtime-only install."""


class TorchBackend:
    """An eval-mode PyTorch model (a ``torch.nn.Module``): (B, 3, 100, 400) float32 numpy ->
    dict of numpy outputs."""

    def __init__(self, model, device: str = "cpu"):
        import torch

        self.torch = torch
        self.device = torch.device(device)
        self.model = model.eval().to(self.device)

    def __call__(self, batch: np.ndarray) -> dict[str, np.ndarray]:
        torch = self.torch
        with torch.inference_mode():
            out = self.model(torch.from_numpy(np.ascontiguousarray(batch, np.float32)).to(self.device))
        return {k: v.float().cpu().numpy() for k, v in out.items()}


class Predictor:
    """Frames or views -> predictions.

    ``backend(batch)`` maps a (B, 3, 100, 400) float32 batch to the raw outputs;
    ``spec`` says how to decode them; ``model_name`` is the registry name.
    """

    def __init__(self, backend: Callable[[np.ndarray], dict], model_name: str, spec: DecodeSpec,
                 source: str = "", metadata: dict | None = None):
        self.backend = backend
        self.model_name = model_name
        self.spec = spec
        self.source = source
        self.metadata = metadata or {}

    @classmethod
    def from_model(cls, model, device: str = "cpu") -> Predictor:
        """Wrap an in-memory PyTorch model (a ``torch.nn.Module`` of the registry; put in eval mode)."""
        from uavpatrol.models import registry

        args = registry.model_args(model)
        return cls(TorchBackend(model, device), registry.model_name(model), DecodeSpec.from_model_args(args),
                   metadata={"model_args": args})

    @classmethod
    def load(cls, path, device: str = "cpu", intra_op_threads: int | None = None) -> Predictor:
        """Load a RUN folder (its best.pt), a .pt checkpoint, or a .onnx file.

        ``device`` applies to PyTorch checkpoints, ``intra_op_threads`` to ONNX Runtime.
        Raises UserError (naming the file) for a missing or foreign file, one whose outputs
        the decoder cannot read (:meth:`checked`), or a PyTorch checkpoint without PyTorch
        installed (saying which extra to install).
        """
        path = Path(path)
        if not path.exists():
            raise UserError(f"model {path} does not exist; give a RUN folder, a .pt checkpoint or a .onnx file")
        if path.suffix == ".onnx":
            backend = OnnxBackend(path, intra_op_threads)
            meta = backend.metadata
            return cls(backend, meta["model_name"], DecodeSpec.from_model_args(meta["model_args"]),
                       source=str(path), metadata=meta).checked()
        try:
            from uavpatrol.models.checkpoint import model_from_checkpoint, read_checkpoint, resolve_checkpoint_path
        except ImportError as exc:
            raise UserError(f"model {path} is a PyTorch checkpoint, which needs the training extra ({exc.name} is "
                            f"not installed): {TRAINING_EXTRA}; or give its .onnx export") from exc
        file = resolve_checkpoint_path(path)
        ckpt = read_checkpoint(file)
        model = model_from_checkpoint(ckpt, file)
        meta = {k: ckpt[k] for k in ("model_name", "model_args", "data_stats", "epoch", "best_val_loss") if k in ckpt}
        return cls(TorchBackend(model, device), ckpt["model_name"], DecodeSpec.from_model_args(ckpt["model_args"]),
                   source=str(file), metadata=meta).checked()

    def checked(self) -> Predictor:
        """This predictor, once it has answered a zero batch with outputs the decoder reads;
        UserError (one line, naming the file) for a model whose outputs are not a uavpatrol
        network's (other names, other shapes, or a run that fails)."""
        try:
            self.predict_batch(np.zeros((1, 3, 100, 400), np.float32))
        except Exception as exc:  # noqa: BLE001 - whatever a foreign graph raises, the user gets one line
            detail = " ".join(str(exc).split())[:300]
            raise UserError(f"model {self.source} does not answer as a uavpatrol network ({type(exc).__name__}: "
                            f"{detail}); give a RUN folder, .pt or .onnx that `uavpatrol train` or "
                            "`uavpatrol export` wrote") from exc
        return self

    def predict_batch(self, batch: np.ndarray) -> list[Prediction]:
        """Already preprocessed (B, 3, 100, 400) float32 inputs -> B predictions."""
        return decode(self.backend(batch), self.spec)

    def predict_views(self, views_bgr: Sequence[np.ndarray]) -> list[Prediction]:
        """BGR uint8 4:1 views (any size) -> predictions, one per view."""
        if len(views_bgr) == 0:
            return []
        return self.predict_batch(preprocess_views(views_bgr))

    def predict_frames(self, frames_bgr: Sequence[np.ndarray]) -> list[Prediction]:
        """BGR uint8 camera frames -> predictions (the flight view is cut out of each)."""
        if len(frames_bgr) == 0:
            return []
        return self.predict_batch(preprocess_frames(frames_bgr))
