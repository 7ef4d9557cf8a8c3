"""``uavpatrol bench label``: the default labeller against the paper's method, same run.

Simulator footage (1920x1080, 30 fps, 60 m, photometric effects including exposure
changes and motion blur) is filmed once per case into ``--label-cache`` and reused: a
nadir clip, a 45-degree oblique clip and a nadir clip with a 1 s motion blur and a 2 s
exit of the navigator from the frame (re-acquisition at work), from world seeds in the
tuning range (600-699).
Each method labels it from the video file (decoding, tracking, matching, crops and
writing all timed); ``sift-full`` labels only the first ``--label-sift-frames`` frames,
being about 100x slower. Accuracy is measured against the clip's truth.csv over the
frames each method read in which the navigator is in view.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from uavpatrol.bench import BenchResult
from uavpatrol.errors import UserError

def _faults():
    from uavpatrol.sim.observe import FootageFault

    return (FootageFault("blur", 8.0, 1.0, 9.0), FootageFault("exit", 15.0, 2.0, 0.8))


CASES = (("nadir", 0.0, False), ("oblique 45 deg", 45.0, False), ("nadir, 1 s blur + 2 s exit", 0.0, True))
"""(name, camera pitch [deg], with the blur and exit faults of :func:`_faults`)."""


def add_arguments(group) -> None:
    group.add_argument("--label-world", type=int, default=600, help="world seed of the nadir clip (+1: oblique)")
    group.add_argument("--label-frames", type=int, default=900, help="frames per clip (default 900 = 30 s)")
    group.add_argument("--label-sift-frames", type=int, default=60, help="frames labelled by sift-full")
    group.add_argument("--label-cache", default="runs/bench-label", help="folder for the filmed clips")


def _footage(cache: Path, world_seed: int, pitch_deg: float, frames: int, faults: bool) -> Path:
    from uavpatrol.sim.observe import ObservationConfig, write_observation
    from uavpatrol.sim.tracking_drone import TrackerConfig
    from uavpatrol.sim.world import load_world

    folder = cache / (f"world{world_seed}-pitch{pitch_deg:g}-frames{frames}" + ("-faults" if faults else ""))
    if not (folder / "truth.csv").is_file():
        config = ObservationConfig(frames=frames, seed=world_seed,
                                   tracker=TrackerConfig(pitch_from_nadir_rad=math.radians(pitch_deg)),
                                   faults=_faults() if faults else ())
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
    truth = read_columns(folder / "truth.csv", ("frame", "direction", "translation", "box_x", "box_y"))
    meta = json.loads((out / "meta.json").read_text())
    width, height = meta["frame_width_px"], meta["frame_height_px"]
    in_view = ((truth["box_x"] >= 0) & (truth["box_y"] >= 0) & (truth["box_x"] + truth["box_w"] <= width)
               & (truth["box_y"] + truth["box_h"] <= height))
    keep = (truth["frame"] < summary.frames) & in_view
    metrics = evaluate(labels["frame"], labels["direction"], labels["translation"],
                       truth["frame"][keep], truth["direction"][keep], truth["translation"][keep])
    return {"fps": summary.frames_per_second, "frames": summary.frames, **metrics.to_dict()}


def run(args) -> BenchResult:
    cache = Path(args.label_cache)
    rows, numbers, notes = [], {}, []
    for offset, (case, pitch, faults) in enumerate(CASES):
        folder = _footage(cache, args.label_world + offset, pitch, args.label_frames, faults)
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
    notes.append(f"clips: {args.label_frames} frames each, world seeds {args.label_world} (nadir), "
                 f"{args.label_world + 1} (oblique) and {args.label_world + 2} (nadir, 9 px blur at 8-9 s, "
                 "navigator out of the frame at 15-17 s), simulator photometric effects on; coverage counts every "
                 "frame with truth and the navigator in view, including the last ~10 that have no later frame "
                 "far enough")
    return BenchResult("label", "Auto-labeler: fast (default) vs sift-full (the paper)", rows, notes, numbers)
