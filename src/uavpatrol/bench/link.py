"""``uavpatrol bench link``: frame arrival -> command sent, over each drone link.

The simulator runs as its own process (``uavpatrol simulate serve``, world 0, true GPS),
exactly as a drone would; the runtime loop flies it in this process over the sim link
(frames in our TCP protocol), MAVLink (PX4 OFFBOARD, camera over the MJPEG stream) and the
DJI-app protocol (camera over the MJPEG stream), one after the other, for
``--link-seconds`` each. The latency of a tick is measured from the moment the link
received the frame to the moment the command left through the link (policy, pilot and
send included). The policy is the oracle (simulator truth at the reported pose) unless
``--link-model`` names a model, so the figure is the runtime's and the links' own cost.
The first second of each flight (video stream start-up) is not counted.
"""

from __future__ import annotations

import socket
import subprocess
import sys
import time


TARGET_P99_MS = 30.0
WARMUP_S = 1.0


def add_arguments(group) -> None:
    group.add_argument("--link-seconds", type=float, default=20.0, help="flight per link [s] (default 20)")
    group.add_argument("--link-model", default=None, help="RUN, .pt or .onnx to fly (default: the oracle)")


def _free_port(kind=socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start_simulator(ports: dict) -> subprocess.Popen:
    command = [sys.executable, "-m", "uavpatrol.cli.main", "simulate", "serve", "--world", "0", "--no-gps-noise",
               "--port", str(ports["sim"]), "--mavlink", f"udpout:127.0.0.1:{ports['mavlink']}",
               "--dji-port", str(ports["dji"]), "--dji-station-port", str(ports["station"]),
               "--video-port", str(ports["video"])]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    for line in process.stdout:
        if line.startswith("camera"):
            return process
    process.kill()
    raise RuntimeError("the simulator server did not start")


def _fly(link, policy, world, seconds: float) -> dict:
    from uavpatrol.control.config import ControllerConfig
    from uavpatrol.runtime.bus import MessageBus
    from uavpatrol.runtime.loop import LoopConfig, RuntimeLoop
    from uavpatrol.runtime.pilot import Pilot
    from uavpatrol.runtime.watchdog import WatchdogConfig

    link.connect(15.0)
    try:
        link.arm_and_takeoff(60.0)
        while link.telemetry() is None:
            time.sleep(0.02)
        telemetry = link.telemetry()
        pilot = Pilot(ControllerConfig(), WatchdogConfig(), link.expected_telemetry_period_s,
                      (telemetry.x_m, telemetry.y_m))
        bus = MessageBus()
        subscription = bus.subscribe(maxlen=1_000_000)
        loop = RuntimeLoop(link, policy, pilot, bus, LoopConfig(duration_s=seconds, preview_every=0))
        loop.run()
        frames = [m for m in subscription.drain() if m.kind == "frame"]
    finally:
        link.disconnect()
    import numpy as np

    keep = [lat for frame, lat in zip(frames, loop.latencies_s) if frame.time_s >= WARMUP_S]
    ms = np.array(keep) * 1e3
    return {"n": len(ms), "p50": float(np.percentile(ms, 50)), "p99": float(np.percentile(ms, 99)),
            "max": float(ms.max())}


def run(args):
    import os

    from uavpatrol.bench import BenchResult
    from uavpatrol.link.djiapp import DjiAppLink
    from uavpatrol.link.geo import GeoOrigin
    from uavpatrol.link.mavlink import MavlinkLink
    from uavpatrol.link.sim import SimLink
    from uavpatrol.policy.loading import load_policy
    from uavpatrol.sim.world import load_world

    world = load_world(0)
    policy = load_policy(args.link_model or "oracle", world)
    ports = {"sim": _free_port(), "mavlink": _free_port(socket.SOCK_DGRAM), "dji": _free_port(),
             "station": _free_port(), "video": _free_port()}
    home = GeoOrigin(*world.origin_lat_lon)
    video = f"http://127.0.0.1:{ports['video']}/video.mjpg"
    process = _start_simulator(ports)
    results = {}
    try:
        links = {
            "sim": lambda: SimLink("127.0.0.1", ports["sim"]),
            "mavlink": lambda: MavlinkLink(f"udp://127.0.0.1:{ports['mavlink']}", video_url=video, geo_origin=home),
            "djiapp": lambda: DjiAppLink("127.0.0.1", ports["dji"], telemetry_port=ports["station"],
                                         video_url=video, geo_origin=home),
        }
        for name, make in links.items():
            results[name] = _fly(make(), policy, world, args.link_seconds)
    finally:
        process.terminate()
        process.wait(10)
    rows = []
    for name, r in results.items():
        verdict = "meets" if r["p99"] <= TARGET_P99_MS else "MISSES"
        rows.append((f"{name}: frame arrival -> command sent, p50 / p99 / max",
                     f"{r['p50']:.1f} / {r['p99']:.1f} / {r['max']:.1f} ms ({r['n']} frames)",
                     f"p99 <= {TARGET_P99_MS:.0f} ms ({verdict})"))
    load = os.getloadavg()[0]
    notes = [f"policy: {args.link_model or 'oracle (simulator truth at the reported pose)'}; simulator in its own "
             f"process; {args.link_seconds:.0f} s per link, first {WARMUP_S:.0f} s not counted",
             f"load average at the end: {load:.1f} on {os.cpu_count()} cores (other work on the machine adds "
             f"scheduling delay to every figure)"]
    return BenchResult("link", "Drone links: frame arrival to command sent", rows, notes,
                       {name: r for name, r in results.items()})
