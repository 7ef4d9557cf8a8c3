"""The pure codecs: exact conversions, strict refusal, and Hypothesis fuzzing of every decoder."""
import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavpatrol.link import djiproto as dj
from uavpatrol.link import mavproto as mp
from uavpatrol.link import simproto as sp
from uavpatrol.link.framing import FramingError, PacketDecoder, encode_packet
from uavpatrol.link.geo import GeoOrigin, compass_deg_from_yaw, yaw_from_compass_deg

HOME = GeoOrigin(47.397742, 8.545594)


def test_virtual_stick_axes_scaling_and_clipping():
    # forward 5 m/s -> roll 0.5 (body x); right 2 m/s -> pitch 0.2 (body y); left turn 15 deg/s -> yaw -0.5
    msg = dj.virtual_stick(5.0, 2.0, math.radians(15.0), 1.0)
    assert msg == {"mission": 2, "roll": 0.5, "pitch": 0.2, "yaw": pytest.approx(-0.5), "throttle": 0.5}
    assert dj.virtual_stick(30.0, -30.0, -10.0, -9.0) == {"mission": 2, "roll": 1.0, "pitch": -1.0,
                                                           "yaw": 1.0, "throttle": -1.0}
    assert dj.virtual_stick(float("nan"), float("inf"), 0.0)["roll"] == 0.0
    back = dj.decode_station_message(json.dumps(dj.virtual_stick(5.0, 2.0, math.radians(15.0), 1.0)))
    assert back.body_command() == pytest.approx((5.0, 2.0, math.radians(15.0), 1.0))


def test_station_messages_are_validated():
    assert dj.decode_station_message('{"mission": 0}').mission == 0
    assert dj.decode_station_message('{"mission": 3}').mission == 3
    wp = dj.waypoints(60.0, [(47.4, 8.5), (47.41, 8.51)])
    assert wp == {"mission": 1, "altitude": 60.0, "way_point_num": 2, "0Lat": 47.4, "0Lng": 8.5,
                  "1Lat": 47.41, "1Lng": 8.51}
    assert dj.decode_station_message(json.dumps(wp)).points_deg == ((47.4, 8.5), (47.41, 8.51))
    for bad, needle in [('{"mission": 2, "yaw": 1.5, "roll": 0, "pitch": 0, "throttle": 0}', "outside"),
                        ('{"mission": 2, "yaw": 0, "roll": 0, "pitch": 0}', "missing"),
                        ('{"mission": 7}', "outside"), ('{"mission": 0, "x": 1}', "unknown"),
                        ('{"mission": 1, "altitude": 50, "way_point_num": 1, "0Lat": 91, "0Lng": 0}', "outside"),
                        ('{"mission": true}', "number"), ("[]", "object")]:
        with pytest.raises(FramingError, match=needle):
            dj.decode_station_message(bad)


def test_app_telemetry_to_runtime_telemetry():
    lat, lon = HOME.to_geodetic(30.0, -40.0)
    # flying north-east (compass 45 deg) at 2 m/s north, 2 m/s east
    text = json.dumps(dj.app_telemetry(lat, lon, 60.0, math.radians(45.0), 2.0, 2.0, -0.5, 80.0, 15.2))
    state, ignored = dj.update_app_state(dj.AppState(), text)
    assert ignored == ()
    t = dj.telemetry_from_app(state, HOME, arrival_s=12.5)
    assert (t.x_m, t.y_m) == pytest.approx((30.0, -40.0), abs=1e-6)
    assert t.yaw_rad == pytest.approx(math.radians(45.0))
    assert (t.forward_mps, t.right_mps, t.up_mps) == pytest.approx((2 * math.sqrt(2), 0.0, 0.5))
    assert (t.battery_percent, t.battery_voltage_v, t.time_s) == (80.0, 15.2, 12.5)
    # sections may come alone; a bad one is refused and changes nothing
    state2, _ = dj.update_app_state(state, '{"battery": {"percent": 50}}')
    assert state2.battery["percent"] == 50 and state2.gps == state.gps
    for bad in ['{"GPS": {"lat": 100, "lon": 0, "altitude": 1, "yaw": 0}}', '{"battery": {"percent": "x"}}',
                "{}", '{"camera": 3}', '{"wind": 3, "battery": {"percent": 101}}']:
        with pytest.raises(FramingError):
            dj.update_app_state(state, bad)
    # fields the protocol does not know are ignored and named, the known ones used
    state3, ignored = dj.update_app_state(state, '{"GPS": {"lat": 1, "lon": 0, "altitude": 1, "yaw": 0, "spin": 3}, '
                                                 '"wind": {"speed": 3}, "battery": {"percent": 40, "cells": 4}}')
    assert ignored == ("GPS.spin", "battery.cells", "wind")
    assert (state3.gps["lat"], state3.battery["percent"]) == (1.0, 40.0)
    assert dj.update_app_state(state, '{"wind": 3}') == (state, ("wind",))


def test_mavlink_setpoint_conventions():
    s = mp.setpoint_from_body(4.0, 1.5, 0.3, 2.0)
    assert (s.coordinate_frame, s.type_mask) == (8, 1479)
    assert (s.vx, s.vy, s.vz, s.yaw_rate) == (4.0, 1.5, -2.0, -0.3)
    assert mp.body_from_setpoint(8, 1479, s.vx, s.vy, s.vz, s.yaw_rate, 0.7) == (4.0, 1.5, 0.3, 2.0)
    # LOCAL_NED: 1 m/s north while facing north (our yaw pi/2) is 1 m/s forward
    f, r, _, _ = mp.body_from_setpoint(1, 1479, 1.0, 0.0, 0.0, 0.0, math.pi / 2)
    assert (f, r) == pytest.approx((1.0, 0.0))
    assert mp.body_from_setpoint(8, 1479 | mp.IGNORE_VELOCITY | mp.IGNORE_YAW_RATE, 3, 3, 3, 3, 0) == (0, 0, 0, 0)
    with pytest.raises(ValueError, match="frame"):
        mp.body_from_setpoint(3, 1479, 0, 0, 0, 0, 0)
    with pytest.raises(ValueError, match="finite"):
        mp.body_from_setpoint(8, 1479, float("nan"), 0, 0, 0, 0)
    assert mp.yaw_from_ned(0.0) == pytest.approx(math.pi / 2)  # north
    assert mp.yaw_from_ned(math.pi / 2) == pytest.approx(0.0)  # east
    assert mp.ned_from_yaw(mp.yaw_from_ned(1.0)) == pytest.approx(1.0)


def test_modes_round_trip_for_both_autopilots():
    assert mp.custom_mode_for("px4", "velocity") == (6 << 16, 6, 0)
    assert mp.custom_mode_for("px4", "return") == ((4 << 16) | (5 << 24), 4, 5)
    assert mp.custom_mode_for("ardupilot", "velocity") == (4, 0, 0)
    for autopilot in mp.AUTOPILOTS:
        for mode in ("velocity", "hold", "return", "land"):
            assert mp.flight_mode_of(autopilot, mp.custom_mode_for(autopilot, mode)[0]) == mode
    assert mp.autopilot_of(12) == "px4" and mp.autopilot_of(3) == "ardupilot" and mp.autopilot_of(8) is None
    with pytest.raises(ValueError):
        mp.custom_mode_for("betaflight", "velocity")


def test_geodesy_round_trip_and_compass():
    lat, lon = HOME.to_geodetic(1234.5, -678.9)
    assert HOME.to_enu(lat, lon) == pytest.approx((1234.5, -678.9), abs=1e-6)
    assert HOME.to_enu(HOME.lat_deg + 1.0, HOME.lon_deg)[1] == pytest.approx(111319.49, abs=0.01)
    assert yaw_from_compass_deg(0.0) == pytest.approx(math.pi / 2)
    assert yaw_from_compass_deg(90.0) == pytest.approx(0.0)
    assert compass_deg_from_yaw(math.pi) == pytest.approx(270.0)


def _server_telemetry(**patch):
    values = dict(sim_time_s=1.0, x_m=1.0, y_m=2.0, altitude_m=60.0, yaw_rad=0.5, roll_rad=0.0, pitch_rad=0.0,
                  forward_mps=3.0, right_mps=0.0, up_mps=0.0, lat_deg=47.0, lon_deg=8.0, battery_percent=90.0,
                  battery_voltage_v=15.0, mode="velocity", armed=True)
    values.update(patch)
    return sp.encode_telemetry(values)


def _decode_server(packet):
    (head, payload), = PacketDecoder().feed(packet)
    return sp.decode_server_packet(head, payload, 3.0)


def test_sim_protocol_round_trip_and_refusals():
    t = _decode_server(_server_telemetry())
    assert (t.time_s, t.x_m, t.y_m, t.mode, t.armed, t.battery_percent) == (3.0, 1.0, 2.0, "velocity", True, 90.0)
    f = _decode_server(sp.encode_frame(4, 0.4, b"\xff\xd8rest"))
    assert (f.index, f.sim_time_s, f.jpeg) == (4, 0.4, b"\xff\xd8rest")
    h = _decode_server(sp.encode_hello(10.0, 47.0, 8.0))
    assert (h.rate_hz, h.home_lat_deg) == (10.0, 47.0)
    for packet, needle in [(_server_telemetry(x_m="far"), "number"), (_server_telemetry(battery_percent=140), "100"),
                           (_server_telemetry(mode="sport"), "mode"), (_server_telemetry(extra=1), "unknown"),
                           (sp.encode_frame(1, 0.1, b"GIF89a"), "JPEG"),
                           (encode_packet({"type": "hello", "protocol": 2, "rate_hz": 10, "home_lat_deg": 0,
                                           "home_lon_deg": 0}), "protocol"),
                           (encode_packet({"type": "gossip"}), "unknown server packet")]:
        with pytest.raises(FramingError, match=needle):
            _decode_server(packet)
    (head, payload), = PacketDecoder().feed(sp.encode_command(sp.VelocityCommand(1.0, -2.0, 0.5, 0.0)))
    assert sp.decode_client_packet(head, payload) == sp.VelocityCommand(1.0, -2.0, 0.5, 0.0)
    (head, payload), = PacketDecoder().feed(encode_packet({"type": "command", "forward_mps": 99.0, "right_mps": 0,
                                                           "yaw_rate_rps": 0}))
    with pytest.raises(FramingError, match="outside"):
        sp.decode_client_packet(head, payload)


json_leaf = st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats(allow_nan=False) | st.text(max_size=8)
finite_leaf = st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats(allow_nan=False,
                                                                                  allow_infinity=False)
json_obj = st.recursive(json_leaf, lambda inner: st.lists(inner, max_size=3)
                        | st.dictionaries(st.text(max_size=10), inner, max_size=4), max_leaves=10)


@settings(max_examples=300, deadline=None)
@given(st.one_of(st.text(max_size=200), json_obj.map(json.dumps),
                 st.fixed_dictionaries({"mission": st.integers(-1, 4)}, optional={
                     "yaw": json_leaf, "roll": json_leaf, "pitch": json_leaf, "throttle": json_leaf,
                     "altitude": json_leaf, "way_point_num": json_leaf, "0Lat": json_leaf, "0Lng": json_leaf,
                 }).map(json.dumps)))
def test_fuzz_station_message_decoder(text):
    try:
        msg = dj.decode_station_message(text)
    except FramingError:
        return
    if msg.stick is not None:
        assert all(-1.0 <= v <= 1.0 for v in msg.stick)
        forward, right, yaw_rate, up = msg.body_command()
        assert abs(forward) <= 10 and abs(right) <= 10 and abs(yaw_rate) <= math.radians(30) + 1e-12


gps_section = st.fixed_dictionaries({"lat": json_leaf, "lon": json_leaf, "altitude": json_leaf, "yaw": json_leaf},
                                    optional={"velocityX": json_leaf, "pitch": json_leaf, "signalLevel": json_leaf})


@settings(max_examples=300, deadline=None)
@given(st.one_of(st.text(max_size=200), json_obj.map(json.dumps),
                 st.fixed_dictionaries({}, optional={"GPS": gps_section | json_obj, "battery": json_obj,
                                                     "gimbal": json_obj, "camera": json_obj}).map(json.dumps)))
def test_fuzz_app_telemetry_decoder(text):
    try:
        state, _ = dj.update_app_state(dj.AppState(), text)
        telemetry = dj.telemetry_from_app(state, HOME, 1.0)
    except FramingError:
        return
    if telemetry is not None:
        assert all(math.isfinite(v) for v in (telemetry.x_m, telemetry.y_m, telemetry.yaw_rad, telemetry.forward_mps))


@settings(max_examples=300, deadline=None)
@given(st.one_of(st.binary(max_size=120), st.lists(finite_leaf, max_size=4).map(lambda o: encode_packet({"v": o})),
                 st.dictionaries(st.sampled_from(sorted(sp._TELEMETRY_KEYS | {"index", "protocol", "rate_hz"})),
                                 finite_leaf | st.text(max_size=8), max_size=17).map(
                     lambda d: encode_packet({"type": "telemetry", **d}))),
       st.binary(max_size=20))
def test_fuzz_sim_protocol_decoders(packet, payload):
    try:
        packets = PacketDecoder(max_packet_bytes=10_000).feed(packet)
    except FramingError:
        return
    for head, body in packets:
        for decode in (lambda: sp.decode_server_packet(head, body + payload, 1.0),
                       lambda: sp.decode_client_packet(head, body + payload)):
            try:
                item = decode()
            except FramingError:
                continue
            if isinstance(item, sp.VelocityCommand):
                assert abs(item.forward_mps) <= sp.MAX_SPEED_MPS and abs(item.yaw_rate_rps) <= sp.MAX_YAW_RATE_RPS


@settings(max_examples=200, deadline=None)
@given(st.sampled_from([1, 8, 9, 2, 12]), st.integers(0, 4095),
       *[st.floats(allow_nan=True, allow_infinity=True, width=32)] * 4, st.floats(-4, 4))
def test_fuzz_setpoint_decoder(frame, mask, vx, vy, vz, yaw_rate, yaw):
    try:
        values = mp.body_from_setpoint(frame, mask, vx, vy, vz, yaw_rate, yaw)
    except ValueError:
        return
    assert all(math.isfinite(v) for v in values)
