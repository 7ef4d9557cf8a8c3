"""``uavpatrol bench control``: one control step, camera frame in, command out, network included.

Each timed step is what a flight's tick does every 100 ms: the policy's prediction for a
400x225 simulator frame (flight view cut, preprocessing, ONNX Runtime, decoding, the
frame's mirror image run in the same batch and averaged in, the road-edge refinement:
:func:`uavpatrol.policy.network.flight_prediction`), its prediction
message, then the :class:`~uavpatrol.runtime.pilot.Pilot`'s decision (watchdog, the
controller's candidates, instructions and safety, the limits). The model is the one given, else
the shipped model if present, else UAVPatrolNet at the paper's size with random weights
(latency does not depend on the weights). Frames come from the simulator env over world 0
with an X-intersection instruction active, so the instruction path is timed too.
"""

from __future__ import annotations

import json
import math
import tempfile
import time
from pathlib import Path


TARGET_P99_MS = 20.0


def add_arguments(group) -> None:
    group.add_argument("--control-model", default=None, help="RUN, .pt or .onnx (default: shipped, else random paper-size)")
    group.add_argument("--control-steps", type=int, default=1000, help="timed control steps")
    group.add_argument("--control-threads", type=int, default=1, help="ONNX Runtime intra-op threads (default 1)")


def _percentiles(times_ms: list[float]) -> tuple[float, float]:
    import numpy as np

    return float(np.percentile(times_ms, 50)), float(np.percentile(times_ms, 99))


def run(args):
    import torch

    from uavpatrol.bench import BenchResult
    from uavpatrol.models.shipped import DEFAULT_MODEL
    from uavpatrol.control.config import ControllerConfig
    from uavpatrol.messages import Operator, Telemetry
    from uavpatrol.models import registry
    from uavpatrol.models.onnx_export import export_onnx
    from uavpatrol.models.predictor import Predictor
    from uavpatrol.policy.network import flight_prediction
    from uavpatrol.policy.road_edges import DEFAULT_EDGE_REFINEMENT, refine_prediction
    from uavpatrol.runtime.pilot import Pilot, prediction_message
    from uavpatrol.runtime.watchdog import WatchdogConfig
    from uavpatrol.sim.env import EnvConfig, PatrolEnv
    from uavpatrol.sim.world import load_world

    env = PatrolEnv(load_world(0), EnvConfig(observation_order="bgr"))
    frame, info = env.reset(seed=0)
    frames = [frame]
    for _ in range(49):
        frame, *_ = env.step((6.0, 0.0, 0.05))
        frames.append(frame)
    with tempfile.TemporaryDirectory() as tmp:
        if args.control_model or DEFAULT_MODEL.is_file():
            source = Path(args.control_model or DEFAULT_MODEL)
            label = source.name
        else:
            torch.manual_seed(0)
            source = export_onnx(registry.build("uavpatrolnet"), Path(tmp) / "uavpatrolnet.onnx")
            label = "UAVPatrolNet paper size, random weights (ONNX)"
        predictor = Predictor.load(source, intra_op_threads=args.control_threads)
        pilot = Pilot(ControllerConfig(), WatchdogConfig())
        left = [Operator(action="instruction", instruction=json.dumps({"turn_deg": 90.0}))]  # the 'left' button
        steps, total, control = args.control_steps, [], []
        for i in range(steps + 20):
            now = 0.1 * i
            telemetry = Telemetry.at_position(now, (info["pose"]["x_m"], info["pose"]["y_m"]), 0.01 * i)
            frame = frames[i % len(frames)]
            tic = time.perf_counter()
            prediction = flight_prediction(predictor, frame, DEFAULT_EDGE_REFINEMENT)
            mid = time.perf_counter()
            message = prediction_message(prediction, i, now, (mid - tic) * 1e3)
            pilot.tick(now, telemetry, now, i, message, left if i == 1 else ())
            toc = time.perf_counter()
            if i >= 20:  # warm-up
                total.append((toc - tic) * 1e3)
                control.append((toc - mid) * 1e3)
        # the refinement's own share, timed apart on the network's answers to the same frames
        raw = [predictor.predict_frames([frame])[0] for frame in frames]
        edges = []
        for i in range(steps):
            tic = time.perf_counter()
            refine_prediction(frames[i % len(frames)], raw[i % len(frames)], DEFAULT_EDGE_REFINEMENT)
            edges.append((time.perf_counter() - tic) * 1e3)
    p50, p99 = _percentiles(total)
    c50, c99 = _percentiles(control)
    e50, e99 = _percentiles(edges)
    verdict = "meets" if p99 <= TARGET_P99_MS else "MISSES"
    rows = [
        (f"control step (frame in, command out), {label}", f"p50 {p50:.2f} ms, p99 {p99:.2f} ms",
         f"p99 <= {TARGET_P99_MS:.0f} ms ({verdict}); 100 ms period at 10 Hz"),
        ("road-edge refinement alone", f"p50 {e50:.3f} ms, p99 {e99:.3f} ms", "part of it"),
        ("pilot alone (prediction message, watchdog, controller, limits)", f"p50 {c50:.3f} ms, p99 {c99:.3f} ms",
         "part of it"),
    ]
    notes = [f"{steps} steps after 20 warm-up, {args.control_threads} ONNX Runtime thread(s), 400x225 frames "
             f"from the simulator (world 0), a 'left' instruction active",
             f"{math.floor(1e3 / p99)} steps/s sustainable at p99"]
    return BenchResult("control", "Control step latency", rows, notes,
                       {"p50_ms": round(p50, 3), "p99_ms": round(p99, 3), "edge_refinement_p50_ms": round(e50, 4),
                        "edge_refinement_p99_ms": round(e99, 4), "controller_p50_ms": round(c50, 4),
                        "controller_p99_ms": round(c99, 4), "model": label})
