"""The demo: from nothing to a flying patrol on the built-in simulator, one step after another.

1. film a navigator in a few training worlds and one held-out world, auto-label the footage;
2. fine-tune the shipped UAVPatrolNet on the new labels for a few minutes (``quick``),
   or train one from scratch (``full``), and export it to ONNX;
3. evaluate it against the shipped baselines (DroNet, TrailNet), the shipped model and the
   random baseline on the held-out recording (the paper's Table I);
4. fly a 1 km patrol with three junction instructions in a held-out world;
5. serve the ground station (until Ctrl-C) so the user can watch and start more patrols.

Every artefact lands under one output folder; :func:`run_demo` returns the headline numbers.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

from uavpatrol.errors import UserError

MODES = ("quick", "full")


@dataclass(frozen=True)
class DemoConfig:
    """What the demo does. World seeds < 1000 train, >= 1000 are held out for testing."""

    out: Path
    mode: str = "quick"
    train_worlds: tuple[int, ...] = (100, 101, 102)
    test_worlds: tuple[int, ...] = (1500,)
    patrol_world: int = 1501
    frames: int = 450
    quick_epochs: int = 2
    full_epochs: int = 20
    workers: int = 2
    threads: int = 2
    station: bool = True
    station_port: int = 8765

    def __post_init__(self):
        if self.mode not in MODES:
            raise UserError(f"unknown demo mode {self.mode!r}; choose {' or '.join(MODES)}")
        if any(w >= 1000 for w in self.train_worlds) or any(w < 1000 for w in (*self.test_worlds, self.patrol_world)):
            raise UserError("demo training worlds must be < 1000 and test/patrol worlds >= 1000 (held out)")


class Steps:
    """Prints numbered step headers with their durations."""

    def __init__(self, total: int):
        self.total, self.index, self.started = total, 0, time.perf_counter()

    def start(self, title: str) -> None:
        self.index += 1
        print(f"\n[{self.index}/{self.total}] {title}  (t = {time.perf_counter() - self.started:.0f} s)", flush=True)


def _recordings(config: DemoConfig, steps: Steps):
    from uavpatrol.workflow.recordings import RecordingSpec, build_recordings

    steps.start("film the navigator and auto-label the footage")
    train = [RecordingSpec(str(w), i, config.frames) for i, w in enumerate(config.train_worlds)]
    test = [RecordingSpec(str(w), 100 + i, config.frames) for i, w in enumerate(config.test_worlds)]
    root = config.out / "recordings"
    train_dirs = build_recordings(train, root / "train", config.workers)
    test_dirs = build_recordings(test, root / "test", config.workers)
    quality = [json.loads((d / "metrics.json").read_text()) for d in (*train_dirs, *test_dirs)]
    labelled = sum(q["labelled"] for q in quality)
    within5 = sum(q["within_5_deg"] * q["compared"] for q in quality) / max(1, sum(q["compared"] for q in quality))
    print(f"  {labelled} frames auto-labeled, {within5:.1%} within 5 deg of the simulator's truth")
    return train_dirs, test_dirs, {"labelled_frames": labelled, "label_within_5_deg": within5}


def _model(config: DemoConfig, train_dirs, steps: Steps) -> Path:
    from uavpatrol.models.onnx_export import export_checkpoint
    from uavpatrol.models.shipped import shipped_model
    from uavpatrol.models.uavpatrolnet import COMPACT_ARGS
    from uavpatrol.training.run import TrainConfig, train

    run = config.out / "model"
    if config.mode == "quick":
        steps.start(f"fine-tune the shipped UAVPatrolNet for {config.quick_epochs} epochs")
        init, epochs, lr = str(shipped_model("uavpatrolnet", ".pt")), config.quick_epochs, 5e-5
    else:
        steps.start(f"train UAVPatrolNet from scratch for {config.full_epochs} epochs")
        init, epochs, lr = None, config.full_epochs, 1e-3
    train(TrainConfig(data=tuple(str(d) for d in train_dirs), out=str(run), model="uavpatrolnet",
                      model_args=dict(COMPACT_ARGS), epochs=epochs, batch_size=32, lr=lr,
                      threads=config.threads, init=init, freeze_batchnorm=init is not None))
    onnx_path, _, diff = export_checkpoint(run / "best.pt", run / "uavpatrolnet.onnx")
    print(f"  exported {onnx_path} (ONNX Runtime within {diff:.1e} of PyTorch)")
    return onnx_path


def _evaluation(config: DemoConfig, model: Path, test_dirs, steps: Steps) -> dict:
    from uavpatrol.evaluation.runner import evaluate
    from uavpatrol.models.shipped import ASSETS_DIR

    steps.start("evaluate against the baselines (Table I)")
    models = [model] + [ASSETS_DIR / f"{n}.onnx" for n in ("dronet", "trailnet") if (ASSETS_DIR / f"{n}.onnx").is_file()]
    report = evaluate([str(d) for d in test_dirs], [str(m) for m in models], config.out / "evaluation")
    markdown = (config.out / "evaluation" / "metrics.md").read_text()
    print(markdown.split("## Table I on this test set", 1)[-1].split("\n## ", 1)[0].strip())
    return report


def _patrol(config: DemoConfig, model: Path, steps: Steps) -> dict:
    from uavpatrol.patrol.session import PatrolRequest, patrol_to_folder
    from uavpatrol.sim.world import load_world

    steps.start(f"fly a 1 km patrol with 3 instructions in held-out world {config.patrol_world}")
    report = patrol_to_folder(load_world(config.patrol_world), PatrolRequest(str(model), threads=min(config.threads, 1)),
                              config.out / "patrol")
    print(f"  direction score {report['direction_score']:.1%}, translation score {report['translation_score']:.1%}, "
          f"instructions {report['instructions_followed']}/{report['instructions_total']}, "
          f"completed {report['completed']}")
    return report


def _station(config: DemoConfig, model: Path, steps: Steps) -> None:
    from uavpatrol.station.launch import StationConfig, build_station, serve_forever
    from uavpatrol.station.simulated import SimulatedPatrols

    steps.start("ground station")
    station = StationConfig(port=config.station_port, worlds=(config.patrol_world,), models=("oracle", str(model)))
    patrols = SimulatedPatrols(models=station.models, worlds=station.worlds)
    hub = build_station(station, map_view=patrols.map_of(config.patrol_world), patrol_starter=patrols.start)
    print(f"  open http://127.0.0.1:{config.station_port}/ and press Start; Ctrl-C ends the demo", flush=True)
    serve_forever(hub, "127.0.0.1", config.station_port)


@dataclass
class DemoResult:
    out: Path
    numbers: dict = field(default_factory=dict)
    artefacts: dict = field(default_factory=dict)


def run_demo(config: DemoConfig) -> DemoResult:
    """Run every step; returns where each artefact is and the headline numbers."""
    steps = Steps(5 if config.station else 4)
    config.out.mkdir(parents=True, exist_ok=True)
    train_dirs, test_dirs, label_numbers = _recordings(config, steps)
    model = _model(config, train_dirs, steps)
    report = _evaluation(config, model, test_dirs, steps)
    patrol = _patrol(config, model, steps)
    result = DemoResult(config.out, numbers={
        **label_numbers, "table_i": next(m["table"] for m in report["models"] if m["source"] == str(model)),
        "patrol_direction_score": patrol["direction_score"], "patrol_translation_score": patrol["translation_score"],
        "patrol_instructions": f"{patrol['instructions_followed']}/{patrol['instructions_total']}",
    }, artefacts={
        "recordings": config.out / "recordings", "model": model, "evaluation": config.out / "evaluation/metrics.md",
        "overlays": config.out / "evaluation/overlays", "patrol video": config.out / "patrol/video.mp4",
        "flown route": config.out / "patrol/route.png", "patrol report": config.out / "patrol/report.json",
    })
    print("\nartefacts:")
    for what, where in result.artefacts.items():
        print(f"  {what:15s} {where}")
    table = result.numbers["table_i"]
    print(f"\nheadline: {result.numbers['label_within_5_deg']:.1%} of auto-labels within 5 deg; UAVPatrolNet "
          f"D acc {table['acc_d']:.1%}, T acc {table['acc_t']:.1%}, RMSE D {table['rmse_d']:.3f}, RMSE T "
          f"{table['rmse_t']:.3f}; patrol direction score {patrol['direction_score']:.1%}, translation score "
          f"{patrol['translation_score']:.1%}, instructions {result.numbers['patrol_instructions']}", flush=True)
    if config.station:
        _station(config, model, steps)
    return result
