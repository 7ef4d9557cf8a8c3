"""Simulated recordings turned into labeled datasets: observe, auto-label, check, in parallel.

One *recording* is one simulated observation flight (``uavpatrol simulate observe``) and
its auto-labeled dataset (``uavpatrol label``), laid out as::

    ROOT/NAME/observation/   video.mp4, truth.csv, meta.json
    ROOT/NAME/labeled/       labels.csv, images/, skipped.csv, meta.json, metrics.json,
                             branches.csv (the branches of junctions ahead, from the world's geometry)

The labels come from the auto-labeler, never from the simulator's truth; truth is used
only to measure the labels (``metrics.json``). Each stage's folder is written
atomically, so a killed build restarted with the same arguments skips the finished
recordings and redoes only the unfinished one. The worker processes die with the build
(on Linux the kernel kills them when their parent dies, even by SIGKILL), so a killed
build leaves no worker filming or writing on its own.
"""

from __future__ import annotations

import ctypes
import math
import os
import signal
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, replace
from pathlib import Path

from uavpatrol.errors import UserError
from uavpatrol.labeling.labels import MIN_MOTION_PX_AT_REFERENCE


JUNCTION_LEAD_M = (10.0, 30.0)
"""A junction recording starts this far [m] before the junction: at 1-1.8 m/s a 900-frame
(30 s) walk then shows the approach, the crossing and the road after it."""

BEND_LEAD_M = (5.0, 20.0)
"""A bend recording starts this far [m] before a sharp bend (an L-corner, often where two
kinds of road meet): a 600-frame (20 s) walk then shows the approach, the turn and the
road after it."""


@dataclass(frozen=True)
class RecordingSpec:
    """What to film: world seed (or road file), observation seed, length and camera."""

    world: str
    seed: int
    frames: int = 900
    altitude_m: float = 60.0
    pitch_deg: float = 0.0
    photometric: bool = True
    keep_video: bool = False
    """Keep observation/video.mp4 after labeling (about 0.1 MB per frame at 1080p)."""
    junctions: bool = False
    """Start the walk 10-30 m before a junction (:data:`JUNCTION_LEAD_M`), so that it crosses one."""
    bends: bool = False
    """Start the walk 5-20 m before a sharp bend (:data:`BEND_LEAD_M`), so that it turns one."""
    straight_on: bool = False
    """At junctions the walker goes straight on where a road does (``NavigatorConfig.straight_on`` 1)."""
    side_paths: bool = False
    """Start the walk 10-30 m before a junction where a narrow path forks off a wider road at a
    shallow angle, and take the path (``lead_into="side-path"``, :func:`uavpatrol.sim.navigator.side_path_branch`)."""
    loose_tracking: bool = False
    """Film with :data:`uavpatrol.sim.tracking_drone.LOOSE_TRACKING` (the navigator off-centre)."""
    hfov_deg: float = 70.0
    """The camera's horizontal field of view [deg]."""
    look: bool = False
    """Domain randomisation of the recording's look (:class:`uavpatrol.sim.looks.LookConfig`)."""
    min_motion_px_at_1920: float = MIN_MOTION_PX_AT_REFERENCE
    """The labeler's minimum walker motion of a pair [px at 1920 px width]
    (:class:`uavpatrol.labeling.pipeline.LabelConfig`; 20, the paper's, ~0.9 m at 60 m).
    Larger values label each frame with the direction to where the walker is further on
    (~91 px: 4 m at 60 m), a label that looks ahead at corners (docs/history.md, 2026-12-14)."""

    def __post_init__(self):
        if self.frames < 30:
            raise UserError(f"a recording needs at least 30 frames, got {self.frames}")
        if not 0.0 <= self.pitch_deg <= 45.0:
            raise UserError(f"camera pitch must lie in 0..45 deg, got {self.pitch_deg}")
        from uavpatrol.labeling.pipeline import LabelConfig

        LabelConfig(min_motion_px_at_1920=self.min_motion_px_at_1920)   # the labeler's own check, before filming
        if sum((self.junctions, self.bends, self.side_paths)) > 1:
            raise UserError("a recording starts before a junction, a bend or a side path, only one: "
                            "build --junctions, --bends and --side-paths recordings apart")

    @property
    def name(self) -> str:
        world = Path(self.world).stem if not str(self.world).isdigit() else f"w{int(self.world):04d}"
        return (f"{world}-s{self.seed:03d}-a{self.altitude_m:g}-p{self.pitch_deg:g}" + ("-j" if self.junctions else "")
                + ("-b" if self.bends else "") + ("-f" if self.side_paths else "") + ("-s" if self.straight_on else "")
                + ("-l" if self.loose_tracking else "") + (f"-h{self.hfov_deg:g}" if self.hfov_deg != 70.0 else "")
                + ("-L" if self.look else "")
                + (f"-m{self.min_motion_px_at_1920:g}" if self.min_motion_px_at_1920 != MIN_MOTION_PX_AT_REFERENCE else ""))


def parse_seed_ranges(text: str) -> list[int]:
    """``"10-13,20"`` -> ``[10, 11, 12, 13, 20]``; UserError for anything else."""
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        try:
            if "-" in part:
                lo, hi = (int(p) for p in part.split("-", 1))
                if hi < lo:
                    raise ValueError
                seeds.extend(range(lo, hi + 1))
            else:
                seeds.append(int(part))
        except ValueError:
            raise UserError(f"cannot read world seeds {text!r}: write them like 10-33 or 1000,1001,1005") from None
    return seeds


def labeled_dir(root, spec: RecordingSpec) -> Path:
    return Path(root) / spec.name / "labeled"


def is_finished(root, spec: RecordingSpec) -> bool:
    return (labeled_dir(root, spec) / "metrics.json").is_file()


def record(spec: RecordingSpec, root) -> dict:
    """Film and label one recording under ``root`` (skipped if already finished)."""
    from uavpatrol.labeling.pipeline import LabelConfig, label_video
    from uavpatrol.labeling.report import write_report
    from uavpatrol.labeling.truth import first_box, road_widths
    from uavpatrol.sim.looks import LookConfig
    from uavpatrol.sim.navigator import NavigatorConfig
    from uavpatrol.sim.observe import ObservationConfig, write_observation
    from uavpatrol.sim.photometric import PhotometricConfig
    from uavpatrol.sim.tracking_drone import LOOSE_TRACKING, TrackerConfig
    from uavpatrol.sim.world import load_world
    from uavpatrol.workflow.junction_branches import write_branches

    folder = Path(root) / spec.name
    observation, labeled = folder / "observation", folder / "labeled"
    if is_finished(root, spec):
        return {"name": spec.name, "status": "already finished", "labeled": str(labeled)}
    if not (observation / "truth.csv").is_file():
        world = load_world(spec.world)
        lead_m = JUNCTION_LEAD_M if spec.junctions or spec.side_paths else BEND_LEAD_M if spec.bends else None
        lead_into = "bend" if spec.bends else "side-path" if spec.side_paths else "junction"
        config = ObservationConfig(
            frames=spec.frames, seed=spec.seed,
            tracker=TrackerConfig(altitude_m=spec.altitude_m, pitch_from_nadir_rad=math.radians(spec.pitch_deg),
                                  **(LOOSE_TRACKING if spec.loose_tracking else {})),
            photometric=replace(PhotometricConfig(), enabled=spec.photometric),
            navigator=NavigatorConfig(straight_on=1.0 if spec.straight_on else 0.0),
            encoder_threads=1, junction_lead_m=lead_m, lead_into=lead_into, hfov_deg=spec.hfov_deg,
            look=LookConfig() if spec.look else None,
        )
        write_observation(world, config, observation, progress=False)
    truth = observation / "truth.csv"
    video = observation / "video.mp4"
    if not video.is_file():
        raise UserError(f"{observation} has no video.mp4 (it was removed after an earlier run); "
                        f"delete {folder} and build again")
    summary = label_video(video, first_box(truth), labeled,
                          LabelConfig(min_motion_px_at_1920=spec.min_motion_px_at_1920), road_widths(truth))
    write_branches(labeled, observation, load_world(spec.world).roads)
    metrics, _, _ = write_report(labeled, truth, None, None)
    if not spec.keep_video:
        video.unlink()
    result = {
        "name": spec.name, "status": "labeled", "labeled": str(labeled), "frames": summary.frames,
        "labelled": summary.labelled, "coverage": metrics.coverage, "within_5_deg": metrics.within_5_deg,
    }
    if not summary.labelled:
        rows = (labeled / "skipped.csv").read_text().splitlines()[1:2]
        result["first_skip"] = rows[0].split(",", 1)[1] if rows else ""
    return result


def recording_outcome(result: dict) -> str:
    """The progress bar's word on one finished recording."""
    if result.get("status") == "already finished":
        return f"{result['name']}: already finished"
    if not result.get("labelled"):
        return f"{result['name']}: no labeled frames"
    return f"{result['name']}: {result['within_5_deg']:.0%} within 5 deg"


def empty_recording_warning(result: dict) -> str | None:
    """A sentence for a recording the labeler gave no labels (it adds nothing to training), else None."""
    if result.get("status") != "labeled" or result.get("labelled"):
        return None
    why = f" ({result['first_skip']})" if result.get("first_skip") else ""
    folder = Path(result["labeled"]).parent
    return (f"warning: {result['name']} has no labeled frames{why}, so it adds nothing to training; "
            f"delete {folder} and build again with another --seed to film it anew")


def build_recordings(specs: list[RecordingSpec], root, workers: int = 2, progress: bool = True) -> list[Path]:
    """Record every spec under ``root`` with ``workers`` processes; returns the labeled folders.

    Finished recordings are skipped. A recording that fails is reported and the others go on;
    UserError at the end if any failed (the finished ones stay).
    """
    from tqdm import tqdm

    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    todo = [s for s in specs if not is_finished(root, s)]
    failures = []
    bar = tqdm(total=len(specs), initial=len(specs) - len(todo), unit="recording", desc="recordings",
               file=sys.stderr, disable=not progress)
    if todo:
        workers = max(1, min(workers, len(todo)))
        with ProcessPoolExecutor(max_workers=workers, initializer=_worker_start, initargs=(os.getpid(),)) as pool:
            futures = {pool.submit(record, spec, root): spec for spec in todo}
            for future in as_completed(futures):
                spec = futures[future]
                try:
                    result = future.result()
                    bar.set_postfix_str(recording_outcome(result))
                    warning = empty_recording_warning(result)
                    if warning is not None:
                        tqdm.write(warning, file=sys.stderr)
                except Exception as exc:  # one failed recording must not lose the others
                    failures.append(f"{spec.name}: {exc}")
                bar.update()
    bar.close()
    if failures:
        raise UserError(f"{len(failures)} recording(s) failed ({'; '.join(failures)}); "
                        f"run the same command again to retry them")
    return [labeled_dir(root, s) for s in specs]


PR_SET_PDEATHSIG = 1
"""prctl(2) option: the signal this process gets when its parent dies."""


def _worker_start(parent_pid: int) -> None:
    _die_with_parent(parent_pid)
    # Each worker process stays on one core: workers, not threads, use the machine.
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import cv2

    cv2.setNumThreads(1)


def _die_with_parent(parent_pid: int) -> None:
    """SIGKILL this process when its parent dies (Linux prctl; elsewhere nothing), and exit
    now if the parent died before that was set."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent_pid:
        os._exit(1)
