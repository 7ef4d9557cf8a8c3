"""``fly --record DIR`` over MAVLink: the camera at full resolution in a frame folder the
labeler reads, a row of times and telemetry per frame, and a .tlog pymavlink replays."""
import csv
import json
import socket

from pymavlink import mavutil

from uavpatrol.labeling.frames import FrameSource
from uavpatrol.link.geo import GeoOrigin
from uavpatrol.link.mavlink import MavlinkLink
from uavpatrol.policy.oracle import OraclePolicy, TelemetryOraclePolicy
from uavpatrol.runtime.flight import FlightPlan, fly
from uavpatrol.runtime.loop import LoopConfig

from link_helpers import free_port, sim_server


def test_a_recorded_flight_is_frames_telemetry_and_a_tlog(world, tmp_path):
    mav_port = free_port(socket.SOCK_DGRAM)
    record = tmp_path / "flight"
    with sim_server(world, sim_port=None, mavlink=f"udpout:127.0.0.1:{mav_port}", video_port=0) as server:
        link = MavlinkLink(f"udp://127.0.0.1:{mav_port}", video_url=server.video_server.url,
                           geo_origin=GeoOrigin(*world.origin_lat_lon))
        plan = FlightPlan(loop=LoopConfig(duration_s=3.0, preview_every=0), log_path=str(tmp_path / "log.jsonl"),
                          record_dir=str(record))
        stats = fly(link, TelemetryOraclePolicy(OraclePolicy(world.roads)), plan)
        size = (server.env.config.width_px, server.env.config.height_px)  # the camera's own resolution
    summary = json.loads((record / "recording.json").read_text())
    assert stats["recording"] == summary and summary["frames"] >= 20  # 10 fps for 3 s and more
    rows = list(csv.DictReader((record / "frames.csv").open()))
    assert len(rows) == summary["frames"] and rows[0]["file"] == "frames/000000.jpg"
    assert all(float(b["capture_time_s"]) > float(a["capture_time_s"]) for a, b in zip(rows, rows[1:]))
    assert rows[-1]["mode"] == "velocity" and float(rows[-1]["altitude_m"]) == 60.0 and rows[-1]["lat_deg"]
    frames = FrameSource(record / "frames")  # what `uavpatrol label DIR/frames` reads
    assert frames.frame_count == summary["frames"]
    assert (frames.width_px, frames.height_px) == (summary["width_px"], summary["height_px"]) == size
    tlog = mavutil.mavlink_connection(str(record / "flight.tlog"))
    kinds = set()
    while (msg := tlog.recv_match()) is not None:
        kinds.add(msg.get_type())
    assert {"HEARTBEAT", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "COMMAND_ACK"} <= kinds
