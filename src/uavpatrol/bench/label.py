"""``uavpatrol bench label``: the default labeller against the paper's method, same run.

Simulator footage (1920x1080, 30 fps, 60 m, photometric effects including exposure
changes and motion blur) is filmed once per case into ``--label-cache`` and reused: a
nadir clip and a 45-degree oblique clip from world seeds in the tuning range (600-699).
Each method labels it from the video file (decoding, tracking, matching, crops and
writing all timed); ``sift-full`` labels only the first ``--label-sift-frames`` frames,
being about 100x slower. Accuracy is measured against the clip's truth.csv over the
frames each method read.
"""

from __future__ import annotations

import math
from pathlib import Path

from uavpatrol.bench import BenchResult
from uavpatrol.errors import UserError

CASES = (("nadir", 0.0), ("oblique 45 deg", 45.0))


def add_arguments(group) -> None:
    group.add_argument("--label-world", type=int, default=600, help="world seed of the nadir clip (+1: oblique)")
    group.add_argument("--label-frames", type=int, default=900, help="frames per clip (default 900 = 30 s)")
    group.add_argument("--label-sift-frames", type=int, default=60, help="frames labelled by sift-full")
    group.add_argument("--label-cache", default="runs/bench-label", help="folder for the filmed clips")


def _footage(cache: Path, world_seed: int, pitch_deg: float, frames: int) -> Path:
    from uavpatrol.sim.observe import ObservationConfig, write_observation
    from uavpatrol.sim.tracking_drone import TrackerConfig
    from uavpatrol.sim.world import load_world

    folder = cache / f"world{world_seed}-pitch{pitch_deg:g}-frames{frames}"
    if not (folder / "truth.csv").is_file():
        config = ObservationConfig(frames=frames, seed=world_seed,
                                   tracker=TrackerConfig(pitch_from_nadir_rad=math.radians(pitch_deg)))
        write_observation(load_world(world_seed), config, folder, progress=True)
    return folder


def _measure(folder: Path, out: Path, method: str, max_frames: int | None) -> dict:
    from uavpatrol.labeling.evaluate import evaluate
    from uavpatrol.labeling.pipeline import LabelConfig, label_video
    from uavpatrol.labeling.truth import first_box, read_columns

    summary = label_video(folder / "video.mp4", first_box(folder / "truth.csv"), out,
                          LabelConfig(method=method), max_frames=max_frames)
    try:
        labels = read_columns(out / "labels.csv", ("frame", "direction", "translation"))
    except UserError:  # no labelled frame at all
        labels = {"frame": [], "direction": [], "translation": []}
    truth = read_columns(folder / "truth.csv", ("frame", "direction", "translation"))
    keep = truth["frame"] < summary.frames
    metrics = evaluate(labels["frame"], labels["direction"], labels["translation"],
                       truth["frame"][keep], truth["direction"][keep], truth["translation"][keep])
    return {"fps": summary.frames_per_second, "frames": summary.frames, **metrics.to_dict()}


def run(args) -> BenchResult:
    cache = Path(args.label_cache)
    rows, numbers, notes = [], {}, []
    for offset, (case, pitch) in enumerate(CASES):
        folder = _footage(cache, args.label_world + offset, pitch, args.label_frames)
        fast = _measure(folder, cache / "out" / f"{offset}-fast", "fast", None)
        sift = _measure(folder, cache / "out" / f"{offset}-sift", "sift-full", args.label_sift_frames)
        speedup = fast["fps"] / sift["fps"]
        numbers[case] = {"fast": fast, "sift-full": sift, "speedup": speedup}
        rows += [
            (f"{case}: fast, frames/s (1920x1080, decoding included)", f"{fast['fps']:.1f}", ">= 30"),
            (f"{case}: sift-full, frames/s", f"{sift['fps']:.2f}", "the paper's method"),
            (f"{case}: speed-up fast / sift-full", f"{speedup:.0f}x", ">= 10x"),
            (f"{case}: fast, labelled frames within 5 deg", f"{fast['within_5_deg']:.1%}", ">= 95 %"),
            (f"{case}: fast, coverage", f"{fast['coverage']:.1%} ({fast['labelled']}/{fast['frames_with_truth']})",
             ">= 90 %"),
            (f"{case}: fast, median / p90 direction error",
             f"{fast['median_direction_error_deg']:.2f} / {fast['p90_direction_error_deg']:.2f} deg", ""),
            (f"{case}: sift-full, within 5 deg (first {sift['frames']} frames)", f"{sift['within_5_deg']:.1%}",
             "paper: > 70 %"),
            (f"{case}: sift-full, coverage (first {sift['frames']} frames)", f"{sift['coverage']:.1%}", ""),
        ]
    notes.append(f"clips: {args.label_frames} frames each, world seeds {args.label_world} (nadir) and "
                 f"{args.label_world + 1} (oblique), simulator photometric effects on; coverage counts every "
                 "frame with truth, including the last ~20 that have no later frame 20 px away")
    return BenchResult("label", "Auto-labeler: fast (default) vs sift-full (the paper)", rows, notes, numbers)
