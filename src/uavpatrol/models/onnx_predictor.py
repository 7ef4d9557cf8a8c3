"""ONNX Runtime inference of an exported model (see :mod:`uavpatrol.models.onnx_export`)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from uavpatrol.errors import UserError

INPUT_NAME = "view"
METADATA_KEY = "uavpatrol"


class OnnxBackend:
    """Runs an exported model: (B, 3, 100, 400) float32 -> dict of raw outputs (numpy).

    ``intra_op_threads``: ONNX Runtime's intra-op thread count (None = its default).
    Graph optimisations are all on. ``metadata``: the dict stored at export
    (model_name, model_args, ...).
    """

    def __init__(self, path, intra_op_threads: int | None = None):
        import onnxruntime as ort

        path = Path(path)
        if not path.is_file():
            raise UserError(f"ONNX model {path} does not exist; export one with "
                            "`uavpatrol export --model RUN --out model.onnx`")
        options = ort.SessionOptions()
        options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        if intra_op_threads is not None:
            options.intra_op_num_threads = int(intra_op_threads)
        options.inter_op_num_threads = 1
        try:
            self.session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
        except Exception as exc:
            raise UserError(f"{path} is not a loadable ONNX model ({exc}); re-export it with `uavpatrol export`") from exc
        meta = self.session.get_modelmeta().custom_metadata_map
        if METADATA_KEY not in meta:
            raise UserError(f"{path} is not a uavpatrol model (no '{METADATA_KEY}' metadata); "
                            "export it with `uavpatrol export`")
        self.metadata = json.loads(meta[METADATA_KEY])
        self.output_names = [o.name for o in self.session.get_outputs()]

    def __call__(self, batch: np.ndarray) -> dict[str, np.ndarray]:
        values = self.session.run(self.output_names, {INPUT_NAME: np.ascontiguousarray(batch, np.float32)})
        return dict(zip(self.output_names, values))
