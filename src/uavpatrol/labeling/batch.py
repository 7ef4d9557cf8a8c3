"""Labelling many videos: worker processes on one machine, or tasks on a Ray cluster.

A job is one video and its initial navigator box; its output is ``OUT/<name>/``, a
dataset folder that appears only when the video is finished (see
:mod:`uavpatrol.labeling.writer`). Restarting the same command after a crash or a kill
skips finished videos and redoes the others, so nothing is lost or done twice.

Where boxes come from, for a folder of videos: ``VIDEO.box`` next to a video (one line
``X,Y,W,H``), else a ``truth.csv`` in the video's folder (simulator footage, first row).
A manifest CSV (columns ``video, box_x, box_y, box_w, box_h``; paths relative to the
manifest) lists videos and boxes explicitly. Road widths (``frame, road_width_frac``, as
``uavpatrol label --road-widths``) come from a ``truth.csv`` in the video's folder, or a
manifest's optional ``road_widths`` column (a CSV path; empty for none).

Ray (``pip install 'uavpatrol[cluster]'``) runs the same jobs as remote tasks; every node
must see the input and output paths (a shared file system).
"""

from __future__ import annotations

import math
import multiprocessing
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from uavpatrol.errors import UserError
from uavpatrol.fileio import atomic_write_json
from uavpatrol.labeling.pipeline import LabelConfig, label_video
from uavpatrol.labeling.truth import first_box, road_widths
from uavpatrol.labeling.writer import is_finished, read_table, remove_stale_partials

VIDEO_SUFFIXES = (".mp4", ".mov", ".avi", ".mkv", ".m4v")


@dataclass(frozen=True)
class Job:
    """One video to label: source, first-frame box ``(x, y, w, h)`` [px], output folder."""

    video: str
    box: tuple[float, float, float, float]
    out_dir: str
    road_widths: str | None = None
    """CSV with ``frame, road_width_frac`` for the labels' road widths, or None."""


def parse_box(text: str, where: str) -> tuple[float, float, float, float]:
    """``X,Y,W,H`` -> four finite floats; UserError naming ``where`` otherwise."""
    try:
        values = tuple(float(v) for v in text.replace(" ", "").split(","))
    except ValueError:
        values = ()
    if len(values) != 4 or not all(math.isfinite(v) for v in values):
        raise UserError(f"{where}: box {text.strip()!r} is not X,Y,W,H (four finite numbers, pixels)")
    return values


def _name(video: Path, root: Path) -> str:
    relative = video.relative_to(root)
    parts = list(relative.parent.parts) + ([] if video.stem == "video" and relative.parent.parts else [video.stem])
    return "__".join(parts) or video.stem


def _widths_beside(video: Path, name: str) -> str | None:
    path = video.parent / name.replace("{video}", video.stem)
    return str(path) if path.is_file() else None


def discover(input_path, out_root, road_widths_name: str = "truth.csv") -> list[Job]:
    """Jobs for a folder of videos or a manifest CSV (see the module docstring).
    ``road_widths_name``: the road-width CSV looked for beside each video of a folder
    (``{video}`` stands for the video's name without suffix)."""
    input_path, out_root = Path(input_path), Path(out_root)
    jobs = []
    if input_path.is_file():
        for number, row in enumerate(read_table(input_path), start=2):
            if "video" not in row:
                raise UserError(f"{input_path} needs a 'video' column (and box_x, box_y, box_w, box_h)")
            video = (input_path.parent / row["video"]).resolve()
            box = parse_box(",".join(row.get(c, "") for c in ("box_x", "box_y", "box_w", "box_h")),
                            f"{input_path}, line {number}")
            widths = (row.get("road_widths") or "").strip()
            jobs.append(Job(str(video), box, str(out_root / _name(video, video.parent)),
                            str((input_path.parent / widths).resolve()) if widths else None))
    elif input_path.is_dir():
        videos = sorted(p for p in input_path.rglob("*") if p.suffix.lower() in VIDEO_SUFFIXES and p.is_file())
        for video in videos:
            box_file = video.with_suffix(".box")
            if box_file.is_file():
                box = parse_box(box_file.read_text(), str(box_file))
            elif (video.parent / "truth.csv").is_file():
                box = first_box(video.parent / "truth.csv")
            else:
                raise UserError(f"no box for {video}: write X,Y,W,H into {box_file.name} beside it "
                                "or give a manifest CSV")
            jobs.append(Job(str(video), box, str(out_root / _name(video, input_path)),
                            _widths_beside(video, road_widths_name)))
    else:
        raise UserError(f"{input_path} does not exist; give a folder of videos or a manifest CSV")
    if not jobs:
        raise UserError(f"no videos ({', '.join(VIDEO_SUFFIXES)}) found in {input_path}")
    names = [job.out_dir for job in jobs]
    if len(set(names)) != len(names):
        raise UserError("two videos map to the same output folder name; rename one of them")
    return jobs


def label_job(job: Job, config: LabelConfig, max_frames: int | None = None) -> dict:
    """Label one job (in a worker), at most ``max_frames`` frames; a dict of its outcome,
    never raising for bad input."""
    import cv2

    cv2.setNumThreads(1)
    started = time.perf_counter()
    try:
        widths = road_widths(job.road_widths) if job.road_widths else None
        summary = label_video(job.video, job.box, job.out_dir, config, widths, max_frames=max_frames)
    except UserError as exc:
        return {"video": job.video, "out_dir": job.out_dir, "status": "failed", "message": str(exc),
                "labelled": 0, "frames": 0, "seconds": round(time.perf_counter() - started, 3)}
    return {"video": job.video, "out_dir": job.out_dir, "status": summary.status, "message": summary.message,
            "labelled": summary.labelled, "frames": summary.frames, "seconds": round(summary.seconds, 3)}


def _run_local(jobs, config, max_frames, workers: int, report):
    if workers == 1:
        for job in jobs:
            report(label_job(job, config, max_frames))
        return
    context = multiprocessing.get_context("spawn")
    with context.Pool(workers) as pool:
        for result in pool.imap_unordered(_label_job_star, [(job, config, max_frames) for job in jobs]):
            report(result)


def _label_job_star(args):
    return label_job(*args)


def _run_ray(jobs, config, max_frames, address: str, report):
    try:
        import ray
    except ImportError:
        raise UserError("--ray needs the ray package: pip install 'uavpatrol[cluster]' "
                        "(or run without --ray to use local worker processes)") from None
    ray.init(address=address or None, ignore_reinit_error=True)
    remote = ray.remote(label_job)
    pending = [remote.remote(job, config, max_frames) for job in jobs]
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        report(ray.get(done[0]))


def run_batch(input_path, out_root, config: LabelConfig = LabelConfig(), workers: int = 2,
              ray_address: str | None = None, log=None, max_frames: int | None = None,
              road_widths_name: str = "truth.csv") -> dict:
    """Label every job of ``input_path`` into ``out_root`` (at most ``max_frames`` frames
    of each video; road widths from ``road_widths_name`` beside each video); skip finished ones.

    Returns the summary also written to ``out_root/batch.json`` after each video: per-video
    outcomes and counts (``done``, ``skipped_finished``, ``failed``, ``pending``).
    ``log(line)`` receives progress.
    """
    if workers < 1:
        raise UserError(f"--workers must be at least 1, got {workers}")
    if max_frames is not None and max_frames < 1:
        raise UserError(f"--frames must be at least 1, got {max_frames}")
    log = log or (lambda line: print(line, file=sys.stderr, flush=True))
    out_root = Path(out_root)
    jobs = discover(input_path, out_root, road_widths_name)
    todo = [job for job in jobs if not is_finished(job.out_dir)]
    for job in todo:
        remove_stale_partials(job.out_dir)
    results = []

    def summary():
        return {"input": str(input_path), "method": config.method, "jobs": [asdict(j) for j in jobs],
                "results": results, "done": sum(r["status"] != "failed" for r in results),
                "skipped_finished": len(jobs) - len(todo), "failed": sum(r["status"] == "failed" for r in results),
                "pending": len(todo) - len(results)}

    def report(result):
        results.append(result)
        atomic_write_json(out_root / "batch.json", summary())
        log(f"[{len(results)}/{len(todo)}] {result['status']}: {result['video']} -> {result['labelled']} labels"
            + (f" ({result['message']})" if result["message"] else ""))

    out_root.mkdir(parents=True, exist_ok=True)
    atomic_write_json(out_root / "batch.json", summary())
    log(f"{len(jobs)} videos, {len(jobs) - len(todo)} already finished, {len(todo)} to label")
    if todo:
        if ray_address is not None:
            _run_ray(todo, config, max_frames, ray_address, report)
        else:
            _run_local(todo, config, max_frames, min(workers, len(todo)), report)
    return summary()
