"""A recorded flight labels end to end: ``simulate-serve`` with a walker in its camera, ``fly
--record DIR`` over the sim protocol on loopback, then ``uavpatrol label DIR/frames`` with
the first frame's box; the labels are compared with the server's exact truth, matched to
the recorded frames by the time stamp the sim protocol gives each frame."""
import csv
import math
import threading

import cv2
import pytest

from uavpatrol.cli.main import main
from uavpatrol.labeling.first_box import propose_boxes
from uavpatrol.labeling.evaluate import evaluate
from uavpatrol.link.sim import SimLink
from uavpatrol.policy.oracle import OraclePolicy, TelemetryOraclePolicy
from uavpatrol.runtime.flight import FlightPlan, fly
from uavpatrol.runtime.loop import LoopConfig
from uavpatrol.sim.env import EnvConfig, GpsConfig, PatrolEnv
from uavpatrol.sim.lead_walker import LeadWalkerConfig
from uavpatrol.sim.server import ServeConfig, SimServer

ALTITUDE_M = 30.0
"""At 30 m and 640 px the walker is 12 px across (23 px at 1920 px and 60 m in the paper's footage)."""


def _number(text: str) -> float:
    return float(text) if text else math.nan


def _fly_recorded(world, folder, duration_s):
    env = PatrolEnv(world, EnvConfig(width_px=640, height_px=360, altitude_m=ALTITUDE_M,
                                     gps=GpsConfig(enabled=False), observation_order="bgr"))
    server = SimServer(env, ServeConfig(sim_port=0, mavlink=None, walker=LeadWalkerConfig()), seed=0)
    server.open()
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    try:
        plan = FlightPlan(altitude_m=ALTITUDE_M, loop=LoopConfig(duration_s=duration_s, preview_every=0),
                          log_path=str(folder / "log.jsonl"), record_dir=str(folder / "flight"))
        fly(SimLink("127.0.0.1", server.sim_server.port), TelemetryOraclePolicy(OraclePolicy(world.roads)), plan)
    finally:
        server.stop()
        thread.join(5.0)
        server.close()
    server.write_walker_truth(folder / "walker_truth.csv")
    return server


@pytest.mark.slow
def test_a_recorded_flight_behind_a_walker_labels_end_to_end(world, tmp_path):
    _fly_recorded(world, tmp_path, 12.0)
    truth = {round(float(r["time_s"]), 3): r for r in csv.DictReader((tmp_path / "walker_truth.csv").open())}
    frames = list(csv.DictReader((tmp_path / "flight" / "frames.csv").open()))
    first = truth[round(float(frames[0]["source_time_s"]), 3)]  # the walker's box in the first recorded frame
    box = ",".join(first[c] for c in ("box_x", "box_y", "box_w", "box_h"))
    # the first-box page would offer it too: its best proposal at the walker's size is the walker
    gray = cv2.imread(str(tmp_path / "flight" / "frames" / "000000.jpg"), cv2.IMREAD_GRAYSCALE)
    x, y, w, h = propose_boxes(gray, float(first["box_w"]))[0]
    assert math.dist((x + w / 2, y + h / 2), (float(first["navigator_x"]), float(first["navigator_y"]))) < 3.0
    assert main(["label", str(tmp_path / "flight" / "frames"), f"--box={box}", "--out", str(tmp_path / "labelled"),
                 "--quiet"]) == 0
    labels = list(csv.DictReader((tmp_path / "labelled" / "labels.csv").open()))
    matched = [(k, truth[round(float(f["source_time_s"]), 3)]) for k, f in enumerate(frames)
               if round(float(f["source_time_s"]), 3) in truth]
    metrics = evaluate([int(r["frame"]) for r in labels], [_number(r["direction"]) for r in labels],
                       [_number(r["translation"]) for r in labels], [k for k, _ in matched],
                       [_number(t["direction"]) for _, t in matched], [_number(t["translation"]) for _, t in matched])
    print(f"recorded {len(frames)} frames, labelled {metrics.labelled} of {metrics.frames_with_truth} "
          f"({100 * metrics.coverage:.1f} %), {100 * metrics.within_5_deg:.1f} % within 5 deg, "
          f"median error {metrics.median_direction_error_deg:.2f} deg")
    assert len(matched) == len(frames)  # every recorded frame has the server's truth
    assert metrics.coverage > 0.5  # most frames
    assert metrics.within_5_deg > 0.9
