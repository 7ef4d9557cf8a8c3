"""``uavpatrol bench infer``: batch-1 latency from a 1920x1080 camera frame to a Prediction.

Each timed call is the whole flight path: cut the flight view, preprocess, run the model,
decode. Measured for ONNX Runtime and for eager PyTorch in the same run, for the model
given (default: the shipped model if present) and for UAVPatrolNet in the paper's size
and the compact deployment size (random weights: latency does not depend on them).
"""

from __future__ import annotations

import statistics
import tempfile
import os
import time
from pathlib import Path


TARGET_MS = 2.0


def add_arguments(group) -> None:
    group.add_argument("--infer-model", default=None, help="RUN, .pt or .onnx to time besides the built-in sizes")
    group.add_argument("--infer-frames", type=int, default=500, help="timed frames per configuration")
    group.add_argument("--infer-threads", type=int, default=2, help="ONNX Runtime / PyTorch intra-op threads")


def _time_ms(fn, frames: int) -> tuple[float, float]:
    for _ in range(max(10, frames // 20)):
        fn()
    times = []
    for _ in range(frames):
        start = time.perf_counter()
        fn()
        times.append((time.perf_counter() - start) * 1e3)
    times.sort()
    return statistics.median(times), times[int(0.9 * (len(times) - 1))]


def run(args):
    import numpy as np
    import torch

    from uavpatrol.bench import BenchResult
    from uavpatrol.models.shipped import DEFAULT_MODEL
    from uavpatrol.data.preprocess import preprocess_frame
    from uavpatrol.models import registry
    from uavpatrol.models.onnx_export import export_onnx
    from uavpatrol.models.predictor import Predictor
    from uavpatrol.models.uavpatrolnet import COMPACT_ARGS

    torch.set_num_threads(args.infer_threads)
    frame = np.random.default_rng(0).integers(0, 256, (1080, 1920, 3), dtype=np.uint8)
    rows, numbers = [], {}
    pre_med, pre_p90 = _time_ms(lambda: preprocess_frame(frame), args.infer_frames)
    rows.append(("preprocessing alone (1920x1080 -> 3x100x400)", f"{pre_med:.3f} ms (p90 {pre_p90:.3f})", "part of 2 ms"))
    numbers["preprocess_ms"] = round(pre_med, 4)
    configs = []
    if args.infer_model or DEFAULT_MODEL.is_file():
        configs.append((f"model {args.infer_model or DEFAULT_MODEL.name}", Path(args.infer_model or DEFAULT_MODEL)))
    configs += [("uavpatrolnet compact (shipped size)", COMPACT_ARGS), ("uavpatrolnet paper size", {})]
    with tempfile.TemporaryDirectory() as tmp:
        for label, source in configs:
            if isinstance(source, dict):
                torch.manual_seed(0)
                model = registry.build("uavpatrolnet", **source)
                onnx_path = export_onnx(model, Path(tmp) / "m.onnx")
                eager = Predictor.from_model(model)
            else:
                eager = Predictor.load(source) if source.suffix != ".onnx" else None
                onnx_path = source
            ort = Predictor.load(onnx_path, intra_op_threads=args.infer_threads) if onnx_path.suffix == ".onnx" else None
            key = label.split(" (")[0].replace(" ", "_")
            if ort is not None:
                med, p90 = _time_ms(lambda: ort.predict_frames([frame]), args.infer_frames)
                ok = "meets" if med <= TARGET_MS else "MISSES"
                rows.append((f"{label}: ONNX Runtime, batch 1", f"{med:.3f} ms (p90 {p90:.3f}), {1e3 / med:.0f} frames/s",
                             f"<= {TARGET_MS} ms ({ok}); paper 24.1 fps on a GTX 970"))
                numbers[f"{key}_onnx_ms"] = round(med, 4)
            if eager is not None:
                med, p90 = _time_ms(lambda: eager.predict_frames([frame]), max(50, args.infer_frames // 5))
                rows.append((f"{label}: eager PyTorch, batch 1", f"{med:.3f} ms (p90 {p90:.3f}), {1e3 / med:.0f} frames/s",
                             "comparison"))
                numbers[f"{key}_torch_ms"] = round(med, 4)
    notes = [f"{args.infer_threads} intra-op thread(s); median over {args.infer_frames} frames after warm-up; "
             "each call: flight-view cut + preprocessing + inference + decoding.",
             "Compact = UAVPatrolNet with head_channels 16 and 256-wide fully connected layers "
             "(models/uavpatrolnet.py COMPACT_ARGS); paper size = the authors' 64 channels and 500-wide layers."]
    notes.append("1-minute load average at the end: %.1f on %d cores (other processes share them; "
                 "contention inflates these figures)" % (os.getloadavg()[0], os.cpu_count()))
    return BenchResult("infer", "Inference latency (batch 1, camera frame to prediction)", rows, notes, numbers)
