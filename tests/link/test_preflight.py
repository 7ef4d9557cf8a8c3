"""``fly`` checks before anything arms: a model that answers NaN, an unwritable log and a
camera that delivers nothing each end the run with a UserError while the simulated
autopilot is still on the ground, disarmed."""
import socket
from types import SimpleNamespace

import numpy as np
import pytest

from uavpatrol.policy.oracle import OraclePolicy
from uavpatrol.errors import UserError
from uavpatrol.link.geo import GeoOrigin
from uavpatrol.link.mavlink import MavlinkLink
from uavpatrol.models.mixture import Mixture
from uavpatrol.runtime.flight import FlightPlan, fly
from uavpatrol.runtime.loop import LoopConfig
from uavpatrol.policy.oracle import TelemetryOraclePolicy

from link_helpers import free_port, sim_server


class NanPolicy:
    def predict(self, image_bgr, telemetry):
        return SimpleNamespace(mixture=Mixture(np.array([1.0]), np.array([float("nan")])), translation=0.0)


def test_a_model_answering_nan_is_refused_before_the_link_is_even_opened():
    port = free_port(socket.SOCK_DGRAM)  # nothing sends here: a connect would wait, then fail otherwise
    link = MavlinkLink(f"udp://127.0.0.1:{port}")
    with pytest.raises(UserError, match="non-finite numbers .* nothing was armed"):
        fly(link, NanPolicy(), FlightPlan(connect_timeout_s=1.0))
    assert link._conn is None


def _on_ground_px4(world, video_url=None):
    mav_port = free_port(socket.SOCK_DGRAM)
    server = sim_server(world, sim_port=None, mavlink=f"udpout:127.0.0.1:{mav_port}", video_port=0,
                        start_flying=False)
    return server, mav_port


def test_an_unwritable_log_and_a_silent_camera_stop_fly_on_the_ground(world, tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    policy = TelemetryOraclePolicy(OraclePolicy(world.roads))
    server_context, mav_port = _on_ground_px4(world)
    with server_context as server:
        home = GeoOrigin(*world.origin_lat_lon)
        link = MavlinkLink(f"udp://127.0.0.1:{mav_port}", video_url=server.video_server.url, geo_origin=home)
        plan = FlightPlan(altitude_m=5.0, loop=LoopConfig(duration_s=0.5), log_path=str(blocker / "flight.jsonl"),
                          connect_timeout_s=5.0)
        with pytest.raises(UserError, match="cannot create folder|not writable"):
            fly(link, policy, plan)
        assert (server.vehicle.snapshot().mode, server.vehicle.snapshot().armed) == ("idle", False)

        dead_video = f"http://127.0.0.1:{free_port()}/video.mjpg"
        link = MavlinkLink(f"udp://127.0.0.1:{mav_port}", video_url=dead_video, geo_origin=home)
        plan = FlightPlan(altitude_m=5.0, loop=LoopConfig(duration_s=0.5), log_path=str(tmp_path / "f.jsonl"),
                          connect_timeout_s=2.0, video=dead_video)
        with pytest.raises(UserError, match=f"no camera frame from video {dead_video} .* nothing was armed"):
            fly(link, policy, plan)
        assert (server.vehicle.snapshot().mode, server.vehicle.snapshot().armed) == ("idle", False)
        assert (tmp_path / "f.jsonl").read_text().startswith('{"log": "uavpatrol-flight"')  # opened before arming
