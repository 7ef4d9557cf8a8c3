import json
import subprocess
import sys

import pytest

from uavpatrol.control.config import ControllerConfig
from uavpatrol.messages import Telemetry
from uavpatrol.control.safety import limit_breach
from uavpatrol.errors import UserError
from uavpatrol.link.geo import GeoOrigin
from uavpatrol.runtime.flight import load_geofence, safety_limits, takeoff_timeout_s


def test_geofence_in_local_metres(tmp_path):
    f = tmp_path / "fence.json"
    f.write_text(json.dumps({"points_m": [[-100, -100], [100, -100], [100, 100], [-100, 100]]}))
    assert load_geofence(f) == ((-100.0, -100.0), (100.0, -100.0), (100.0, 100.0), (-100.0, 100.0))


def test_geojson_geofence_is_placed_with_the_geo_origin_and_its_closing_vertex_dropped(tmp_path):
    origin = GeoOrigin(48.0, 11.0)
    ring = [[11.0, 48.0], [11.001, 48.0], [11.001, 48.001], [11.0, 48.0]]
    f = tmp_path / "fence.geojson"
    f.write_text(json.dumps({"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [ring]}}))
    fence = load_geofence(f, origin)
    assert len(fence) == 3 and fence[0] == pytest.approx((0.0, 0.0))
    east, north = origin.to_enu(48.001, 11.001)
    assert fence[2] == pytest.approx((east, north))
    assert east == pytest.approx(74.49, abs=0.01) and north == pytest.approx(111.32, abs=0.01)  # WGS-84 radius
    with pytest.raises(UserError, match="--geo-origin"):
        load_geofence(f)


@pytest.mark.parametrize("content,message", [
    ("not json", "cannot read geofence"),
    (json.dumps({"points_m": [[0, 0], [1, 1]]}), "at least 3 finite vertices, got 2"),
    (json.dumps({"type": "LineString", "coordinates": []}), "GeoJSON Polygon"),
])
def test_a_bad_geofence_names_the_file(tmp_path, content, message):
    f = tmp_path / "bad.json"
    f.write_text(content)
    with pytest.raises(UserError, match=message) as info:
        load_geofence(f)
    assert "bad.json" in str(info.value)


def test_user_limits_reach_the_controller_and_its_safety_layer():
    config = safety_limits(ControllerConfig(), max_speed_mps=5.0, max_distance_m=400.0, low_battery_pct=30.0,
                           geofence_m=[(-50, -50), (50, -50), (50, 50), (-50, 50)])
    assert (config.max_forward_mps, config.cruise_speed_mps, config.return_speed_mps) == (5.0, 5.0, 5.0)
    assert config.max_distance_from_home_m == 400.0 and config.low_battery_fraction == 0.3
    assert safety_limits(ControllerConfig()) == ControllerConfig()

    assert limit_breach(Telemetry.at_position(0.0, (0.0, 0.0), 0.0), (0.0, 0.0), config) is None
    assert limit_breach(Telemetry.at_position(0.0, (60.0, 0.0), 0.0), (0.0, 0.0), config) == "outside the geofence"
    with pytest.raises(UserError, match="max_forward_mps"):
        safety_limits(ControllerConfig(), max_speed_mps=20.0)


def test_fly_refuses_a_speed_limit_beyond_the_paper_range_before_it_connects():
    result = subprocess.run([sys.executable, "-m", "uavpatrol.cli.main", "fly", "--link", "sim:127.0.0.1:9",
                             "--model", "oracle", "--world", "3", "--no-station", "--max-speed", "12"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert "max_forward_mps = 12.0 must be in (0, 10] m/s" in result.stderr


def test_fly_refuses_a_bad_controller_file_before_it_connects(tmp_path):
    bad = tmp_path / "controller.json"
    bad.write_text('{"turn_hold_translation_weight": 2}')
    result = subprocess.run([sys.executable, "-m", "uavpatrol.cli.main", "fly", "--link", "sim:127.0.0.1:9",
                             "--model", "oracle", "--world", "3", "--no-station", "--controller", str(bad)],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert f"controller file {bad}: controller config: turn_hold_translation_weight = 2 must be in [0, 1]" in (
        result.stderr)


def test_the_take_off_timeout_leaves_room_for_a_slow_climb():
    assert takeoff_timeout_s(60.0) == 90.0  # PX4's default 1.5 m/s climbs 60 m in 40 s
    assert takeoff_timeout_s(120.0) == 150.0 and takeoff_timeout_s(0.0) == 30.0


def test_fly_tightens_the_yaw_limit_to_what_the_link_can_command():
    import math

    from uavpatrol.link import djiproto
    from uavpatrol.link.djiapp import DjiAppLink
    from uavpatrol.link.sim import SimLink
    from uavpatrol.runtime.flight import link_limits

    dji = link_limits(ControllerConfig(), DjiAppLink("127.0.0.1"))
    assert dji.max_yaw_rate_rps == pytest.approx(math.radians(30.0))
    assert djiproto.virtual_stick(0.0, 0.0, dji.max_yaw_rate_rps)["yaw"] == pytest.approx(-1.0)  # full stick
    assert link_limits(ControllerConfig(), SimLink()) == ControllerConfig()
    tight = ControllerConfig(max_yaw_rate_rps=0.2)
    assert link_limits(tight, DjiAppLink("127.0.0.1")) is tight  # never loosened
