"""``uavpatrol patrol bench``: every policy on the same held-out worlds, side by side.

For each world seed (from 1000: never used in training) a 1 km route with 3 junction
instructions is generated once, and every policy (the models given, plus the oracle on
simulator truth) flies it at 60 m with GPS noise on, through the same controller; the
networks with the road-edge refinement of :mod:`uavpatrol.policy.road_edges` unless
``--edge-refinement off`` (``both``: a second row per network without it). Writes
``OUT/runs/<world>/<policy>.json`` (each patrol's report), ``OUT/table.md`` and
``OUT/table.json``.

Road files (``road_files``: OpenStreetMap, GeoJSON, shapefile, GeoPackage, OSMnx GraphML)
are worlds too: each file gets ``worlds`` routes, one per route seed from ``first_seed``,
each 1 km with 3 junction instructions or, where the file holds none that long, the
longest of 900, 800 ... 500 m it holds (:func:`file_route`); their reports go to
``OUT/runs/<file>-route<seed>/``.

``--noise-seeds K`` flies every route K times, each under its own draw of GPS noise
(:func:`flight_seed`): one draw per route decides a route's outcome by luck more often
than one would think (the shipped controller, tuned on the first draw of tuning worlds
900-979, completed 64 of those 80 routes but 62 and 59 under two other draws). ``--jobs
N`` flies N worlds at once in N processes (one per core).
"""

from __future__ import annotations

import math
import multiprocessing
import re
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np

from uavpatrol.control.config import ControllerConfig
from uavpatrol.errors import UserError
from uavpatrol.fileio import atomic_write_bytes, atomic_write_json, atomic_write_text
from uavpatrol.policy.road_edges import DEFAULT_EDGE_REFINEMENT, EdgeRefinementConfig
from uavpatrol.patrol.report import draw_failure, failure_window
from uavpatrol.patrol.route import corner_instructions
from uavpatrol.patrol.session import fly, load_route
from uavpatrol.policy.loading import ORACLE, load_policy
from uavpatrol.sim.env import EnvConfig
from uavpatrol.sim.road_import import DEFAULT_HIGHWAYS

PAPER_ROWS = [("paper: UAVPatrolNet (real flight)", 0.866, 0.807), ("paper: pilot, one month", 0.881, 0.833)]


HELD_OUT_FIRST_SEED = 1000
"""World seeds from here up are held out: never trained or tuned on."""
FILE_ROUTE_LENGTHS_M = (1000.0, 900.0, 800.0, 700.0, 600.0, 500.0)
"""Route lengths tried on a road file, longest first (:func:`file_route`)."""
NOISE_SEED_STRIDE = 100003
"""Flight seeds of a route's later GPS-noise draws step by this prime (:func:`flight_seed`)."""


def flight_seed(world_seed: int, noise_index: int) -> int:
    """The env's seed (its GPS noise) for flight ``noise_index`` (0, 1, ...) of a world's route:
    the world's own seed for the first, so that a one-draw bench flies what it always
    flew, then ``world_seed + 100003 * noise_index``. ValueError for a negative index."""
    if noise_index < 0:
        raise ValueError(f"noise_index must be >= 0, got {noise_index}")
    return world_seed + NOISE_SEED_STRIDE * noise_index


def run_file_name(name: str, noise_index: int) -> str:
    """``OUT/runs/<world>/`` file of one flight: ``uavpatrolnet.json``, then ``uavpatrolnet-noise1.json`` ..."""
    return f"{file_stem(name)}{f'-noise{noise_index}' if noise_index else ''}.json"


def parse_models(items: list[str] | None) -> dict[str, str]:
    """``NAME=RUN_OR_FILE`` (or a bare path, named after its file) -> {name: spec}; the oracle last."""
    models: dict[str, str] = {}
    for item in items or []:
        name, sep, spec = item.partition("=")
        if not sep:
            name, spec = Path(item).stem, item
        if not name or not spec:
            raise UserError(f"model {item!r}: give NAME=RUN_OR_FILE, e.g. uavpatrolnet=runs/uavpatrolnet")
        if name in models:
            raise UserError(f"model name {name!r} given twice; name each model once")
        models[name] = spec
    models[ORACLE] = ORACLE
    return models


def wilson_interval(successes: int, trials: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval (z = 1.96: 95 %) of a success rate, as fractions in [0, 1].

    With 20 routes a rate is only known to a few tens of per cent (16 of 20: 58-92 %), so
    the table gives the interval beside the rate. ValueError for ``trials`` < 1 or a count
    outside ``0..trials``.
    """
    if trials < 1 or not 0 <= successes <= trials:
        raise ValueError(f"need 0 <= successes <= trials and trials >= 1, got {successes} of {trials}")
    p = successes / trials
    z2 = z * z
    denominator = 1.0 + z2 / trials
    centre = (p + z2 / (2 * trials)) / denominator
    half = z * math.sqrt(p * (1 - p) / trials + z2 / (4 * trials * trials)) / denominator
    return max(0.0, centre - half), min(1.0, centre + half)


def completed_every_instruction(report: dict) -> bool:
    """A patrol's outcome as the bench counts it: the route completed with every
    instruction followed (a run that failed with an error counts as not completed)."""
    return ("error" not in report and bool(report["completed"])
            and report["instructions_followed"] == report["instructions_total"])


def summarise(reports: list[dict]) -> dict:
    """Means over a policy's patrols (failed runs count as not completed)."""
    flown = [r for r in reports if "error" not in r]
    perfect = [completed_every_instruction(r) for r in flown]
    return {
        "patrols": len(reports), "failed_runs": len(reports) - len(flown),
        "direction_score": float(np.mean([r["direction_score"] for r in flown])) if flown else float("nan"),
        "translation_score": float(np.mean([r["translation_score"] for r in flown])) if flown else float("nan"),
        "completed_all_followed": float(np.sum(perfect) / max(len(reports), 1)),
        "completed_all_followed_count": int(np.sum(perfect)),
        "completed_all_followed_ci95": list(wilson_interval(int(np.sum(perfect)), len(reports))) if reports else None,
        "completed": float(np.sum([r["completed"] for r in flown]) / max(len(reports), 1)),
        "instructions_followed": int(sum(r["instructions_followed"] for r in flown)),
        "instructions_total": int(sum(r["instructions_total"] for r in flown)),
        "off_road_s": float(np.mean([r["off_road_s"] for r in flown])) if flown else float("nan"),
        "distance_m": float(np.mean([r["distance_m"] for r in flown])) if flown else float("nan"),
        "policy_p99_ms": float(np.max([r["policy"]["latency_ms"]["p99"] for r in flown])) if flown else float("nan"),
    }


def table_markdown(summary: dict[str, dict], worlds: list[int], noise_seeds: int = 1, first_draw: int = 0,
                   corners: bool = False, road_files: list[str] | None = None) -> str:
    """The bench's table; ``worlds`` are the world seeds, or with ``road_files`` the route seeds of each file."""
    which = f" {first_draw}-{first_draw + noise_seeds - 1}" if first_draw > 0 else ""
    routes = len(worlds) * len(road_files or [None])
    draws = (f" x {noise_seeds} draws{which} of GPS noise ({routes * noise_seeds} patrols per policy)"
             if noise_seeds > 1 else (f", GPS-noise draw {first_draw}" if first_draw > 0 else ""))
    if road_files:
        where = (f"Closed-loop patrols on {len(road_files)} road file{'s' if len(road_files) > 1 else ''} "
                 f"({', '.join(Path(f).name for f in road_files)}), {len(worlds)} routes each "
                 f"(route seeds {worlds[0]}-{worlds[-1]}){draws}, routes of 1 km (or the longest of 900-500 m "
                 "the file holds) with 3 instructions")
    else:
        kind = "held-out" if worlds[0] >= HELD_OUT_FIRST_SEED else "tuning"
        where = (f"Closed-loop patrols on {len(worlds)} {kind} worlds (seeds {worlds[0]}-{worlds[-1]}){draws}, "
                 "1 km routes with 3 instructions")
    lines = [where + (" (and one on every sharp corner of the route)" if corners else "")
             + ", 60 m, GPS noise on.", "",
             "| policy | direction score | translation score | completed, every instruction followed | "
             "instructions followed | off road [s] | distance [m] |", "|---|---|---|---|---|---|---|"]
    for name, s in summary.items():
        lines.append(f"| {name} | {s['direction_score']:.1%} | {s['translation_score']:.1%} | "
                     f"{_rate_cell(s)} | {s['instructions_followed']}/{s['instructions_total']} | "
                     f"{s['off_road_s']:.1f} | {s['distance_m']:.0f} |")
    for name, d, t in PAPER_ROWS:
        lines.append(f"| {name} | {d:.1%} | {t:.1%} | - | - | - | - |")
    return "\n".join(lines)


def _rate_cell(s: dict) -> str:
    """``80% (16/20; 95% CI 58-92%)``: the rate, the count, and what 20 routes can tell."""
    low, high = s["completed_all_followed_ci95"]
    return (f"{s['completed_all_followed']:.0%} ({s['completed_all_followed_count']}/{s['patrols']}; "
            f"95% CI {100 * low:.0f}-{high:.0%})")


NETWORK_ONLY_SUFFIX = " (network only)"
EDGE_REFINEMENT_MODES = ("on", "off", "both", "no-edges")
SINGLE_RULE_OFF = {"no-edges": replace(DEFAULT_EDGE_REFINEMENT, refine_edges=False)}
"""``--edge-refinement`` modes that fly the networks with one post-processing rule off."""


def policy_variants(models: dict[str, str], edge_refinement: str) -> dict[str, tuple[str, EdgeRefinementConfig | None]]:
    """Table row name -> (model spec, road-edge refinement or None) for ``--edge-refinement``.

    ``on``: every model with the refinement (:mod:`uavpatrol.policy.road_edges`); ``off``:
    the networks alone; ``both``: each model twice, the second row named
    ``NAME (network only)``; ``no-edges``: every model with mirror averaging but not the
    road-edge refinement (:data:`SINGLE_RULE_OFF`). The oracle needs
    no refinement and is flown once.
    """
    if edge_refinement not in EDGE_REFINEMENT_MODES:
        raise UserError(f"--edge-refinement must be one of {', '.join(EDGE_REFINEMENT_MODES)}, "
                        f"got {edge_refinement!r}")
    variants = {}
    for name, spec in models.items():
        if spec == ORACLE:
            variants[name] = (spec, None)
            continue
        if edge_refinement in SINGLE_RULE_OFF:
            variants[f"{name} ({edge_refinement})"] = (spec, SINGLE_RULE_OFF[edge_refinement])
        if edge_refinement in ("on", "both"):
            variants[name] = (spec, DEFAULT_EDGE_REFINEMENT)
        if edge_refinement in ("off", "both"):
            variants[name + (NETWORK_ONLY_SUFFIX if edge_refinement == "both" else "")] = (spec, None)
    return variants


def file_stem(name: str) -> str:
    """A row name as a file name: ``uavpatrolnet (network only)`` -> ``uavpatrolnet-network-only``."""
    return re.sub(r"[^A-Za-z0-9._-]+", "-", name).strip("-") or "policy"


def file_route(world, seed: int):
    """The route of ``seed`` on an imported world: 1 km with 3 junction instructions, or the
    longest of :data:`FILE_ROUTE_LENGTHS_M` the world holds; UserError (the shortest's
    reason) when it holds none of 500 m."""
    for length_m in FILE_ROUTE_LENGTHS_M:
        try:
            return load_route("auto", world, seed, length_m=length_m)
        except UserError as exc:
            reason = exc
    raise reason


_WORLDS: dict[tuple, object] = {}


def _world(spec, highways: tuple[str, ...]):
    """The world of a seed or road file, loaded once per process (a file's routes share it)."""
    from uavpatrol.sim.world import load_world

    key = (spec, highways)
    if key not in _WORLDS:
        _WORLDS.clear()
        _WORLDS[key] = load_world(spec, highways=highways)
    return _WORLDS[key]


def _fly_world(task: tuple) -> tuple[str, list[tuple[str, dict]]]:
    """Every policy variant on one world's route under one GPS-noise draw: (run folder name,
    [(row name, report)]). ``world`` is a seed (the route's seed too) or a road file."""
    world_spec, seed, noise_index, variants, threads, controller, corners, highways = task
    world = _world(world_spec, highways)
    route = load_route("auto", world, seed) if world.seed is not None else file_route(world, seed)
    instructions = list(route.instructions) + (list(corner_instructions(route, world.roads)) if corners else [])
    results = []
    for name, (spec, edges) in variants.items():
        policy = load_policy(spec, world, threads, edges, oracle_at="truth")
        try:
            flown = fly(world, policy, route, instructions, [], controller, EnvConfig(observation_order="bgr"),
                        flight_seed(seed, noise_index))
        except (RuntimeError, ValueError) as exc:
            report = {"error": f"{type(exc).__name__}: {exc}"}
        else:
            report = flown.report
            if not completed_every_instruction(report):  # drawn outside the flight's error handling
                report["failure_picture"] = failure_picture(world, route, instructions, flown.rows, report, name)
        report["model"] = {"name": name, "spec": spec, "edge_refinement": None if edges is None else edges.to_dict()}
        report["noise_index"] = noise_index
        results.append((name, report))
    return (world.name if world.seed is not None else f"{world.name}-route{seed}"), results


def failure_picture(world, route, instructions, rows: list[dict], report: dict, name: str) -> bytes:
    """JPEG of the map around where a patrol left its route (:func:`uavpatrol.patrol.report.draw_failure`)."""
    line = route.polyline(world.roads)
    track = np.array([(r["x_m"], r["y_m"]) for r in rows], float)
    window = failure_window(line, report["route_progress_m"], track)
    view = world.render_view(window.image_from_ground, window.width_px, window.height_px)
    caption = (f"{world.name} {name}: {report['end_reason']} after {report['route_progress_m']:.0f} of "
               f"{report['route_length_m']:.0f} m, instructions {report['instructions_followed']}/"
               f"{report['instructions_total']}")
    ok, encoded = cv2.imencode(".jpg", draw_failure(view, window, line, route, track, instructions, caption),
                               [cv2.IMWRITE_JPEG_QUALITY, 85])
    if not ok:
        raise RuntimeError(f"could not encode the failure picture of {world.name} {name}")
    return encoded.tobytes()


def _fly_task(task: tuple) -> tuple[tuple, tuple[str, list[tuple[str, dict]]]]:
    """:func:`_fly_world` with its task beside the result, for results out of order."""
    return task, _fly_world(task)


def patrol_bench(models: dict[str, str], worlds: int, first_seed: int, out: Path, threads: int | None = None,
                 progress: bool = True, tuning: bool = False, edge_refinement: str = "on",
                 noise_seeds: int = 1, jobs: int = 1, controller: ControllerConfig | None = None,
                 first_noise_draw: int = 0, corners: bool = False, road_files: list[str] | None = None,
                 highways: tuple[str, ...] = DEFAULT_HIGHWAYS) -> str:
    """Fly every model on every world (``noise_seeds`` times each, under as many draws of
    GPS noise from draw ``first_noise_draw`` on), ``jobs`` worlds at once, every flight with
    ``controller`` (the defaults when None); returns the markdown table (also written to ``out``).
    ``corners``: every route also gets a map instruction on each sharp corner it turns at
    (:func:`uavpatrol.patrol.route.corner_instructions`), besides its junction instructions.
    ``road_files``: fly ``worlds`` routes on each of these files instead (route seeds from
    ``first_seed``), over their roads of the ``highways`` classes.

    Seeds from :data:`HELD_OUT_FIRST_SEED` up are held out for evaluation; ``tuning``
    instead requires every seed to lie below it (worlds for tuning controllers and views).
    """
    if worlds < 1:
        raise UserError(f"--worlds must be at least 1, got {worlds}")
    if noise_seeds < 1:
        raise UserError(f"--noise-seeds must be at least 1, got {noise_seeds}")
    if jobs < 1:
        raise UserError(f"--jobs must be at least 1, got {jobs}")
    if first_noise_draw < 0:
        raise UserError(f"--first-noise-draw must be at least 0, got {first_noise_draw}")
    controller = controller or ControllerConfig()
    draws = list(range(first_noise_draw, first_noise_draw + noise_seeds))
    if road_files:
        pass  # a file's route seeds only draw its routes: which files tune and which evaluate is the user's
    elif tuning and first_seed + worlds > HELD_OUT_FIRST_SEED:
        raise UserError(f"--tuning worlds must lie below seed {HELD_OUT_FIRST_SEED} (held out); "
                        f"seeds {first_seed}-{first_seed + worlds - 1} reach into them")
    elif not tuning and first_seed < HELD_OUT_FIRST_SEED:
        raise UserError(f"world seeds below {HELD_OUT_FIRST_SEED} are for training and tuning; use "
                        f"--first-seed >= {HELD_OUT_FIRST_SEED}, or --tuning to fly tuning worlds")
    variants = policy_variants(models, edge_refinement)
    out = Path(out)
    seeds = list(range(first_seed, first_seed + worlds))
    specs = [str(f) for f in road_files] if road_files else [None]
    tasks = [(seed if spec is None else spec, seed, k, variants, threads, controller, corners, tuple(highways))
             for k in draws for spec in specs for seed in seeds]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(tasks) * len(variants), unit="patrol", desc="patrol-bench")
    flown: dict[tuple[int, int], list[tuple[str, dict]]] = {}
    pictures: list[str] = []

    def keep(task, world_and_results):
        world_name, results = world_and_results
        flown[task[:3]] = results
        for name, report in results:
            picture = report.pop("failure_picture", None)
            picture_path = out / "runs" / world_name / run_file_name(name, task[2]).replace(".json", "-failed.jpg")
            if picture is not None:  # where the patrol left the route, beside its report
                report["failure_picture"] = picture_path.name
                atomic_write_bytes(picture_path, picture)
                pictures.append(str(picture_path.relative_to(out)))
            else:
                picture_path.unlink(missing_ok=True)  # an earlier run's, into the same folder
            atomic_write_json(out / "runs" / world_name / run_file_name(name, task[2]), report)
        if bar is not None:
            bar.update(len(results))

    if jobs == 1 or len(tasks) == 1:
        for task in tasks:
            keep(task, _fly_world(task))
    else:
        # spawn, not fork: a forked copy of a process that already holds ONNX Runtime's
        # thread pools (a test run, the station) can hang
        # results as they come (the bar moves with them); the table keeps the tasks' order
        with multiprocessing.get_context("spawn").Pool(min(jobs, len(tasks))) as pool:
            for task, results in pool.imap_unordered(_fly_task, tasks):
                keep(task, results)
    if bar is not None:
        bar.close()
    reports: dict[str, list[dict]] = {name: [] for name in variants}
    for task in tasks:
        for name, report in flown[task[:3]]:
            reports[name].append(report)
    summary = {name: summarise(r) for name, r in reports.items()}
    table = table_markdown(summary, seeds, noise_seeds, first_noise_draw, corners, road_files)
    atomic_write_text(out / "table.md", table + "\n")
    atomic_write_json(out / "table.json", {"worlds": seeds, "road_files": specs if road_files else [],
                                           "highways": list(highways), "noise_seeds": noise_seeds,
                                           "noise_draws": draws,
                                           "flight_seeds": [[flight_seed(s, k) for k in draws] for s in seeds],
                                           "models": models, "edge_refinement": edge_refinement,
                                           "controller": controller.to_dict(), "corner_instructions": corners,
                                           "summary": summary, "failure_pictures": sorted(pictures),
                                           "paper": [{"name": n, "direction_score": d, "translation_score": t}
                                                     for n, d, t in PAPER_ROWS]})
    return table
