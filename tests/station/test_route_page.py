"""A patrol started from the page over a road file flies a planned route, and the page
draws it: the route's line under the track and its instruction points (real simulator,
runtime loop, oracle policy, real chromium), on a hand-written GeoJSON grid of streets."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from uavpatrol.patrol.bench import file_route
from uavpatrol.station.launch import StationConfig, build_station, start_station_thread
from uavpatrol.station.simulated import ROUTE_VIEW_STEP_M, SimulatedPatrols, route_view

CENTRE = (8.5456, 47.3977)  # lon, lat
M_LAT = 1 / 111_320.0
M_LON = 1 / (111_320.0 * math.cos(math.radians(CENTRE[1])))


@pytest.fixture(scope="module")
def grid_file(tmp_path_factory):
    """Four north-south and four east-west 600 m streets, 200 m apart: 16 crossings."""
    def lon_lat(x_m, y_m):
        return [CENTRE[0] + x_m * M_LON, CENTRE[1] + y_m * M_LAT]

    features = []
    for k in range(4):
        c = -300 + 200 * k
        for line in ([(c, v) for v in range(-300, 301, 200)], [(v, c) for v in range(-300, 301, 200)]):
            features.append({"type": "Feature", "properties": {"highway": "residential", "width": 8},
                             "geometry": {"type": "LineString", "coordinates": [lon_lat(*p) for p in line]}})
    path = tmp_path_factory.mktemp("grid") / "grid.geojson"
    path.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    return str(path)


@pytest.fixture(scope="module")
def patrols(grid_file):
    return SimulatedPatrols(models=("oracle",), worlds=(grid_file,), map_size_px=1024)


def test_the_route_view_is_the_planned_line_every_4_m_and_its_instructions(patrols, grid_file):
    world = patrols.world(grid_file)
    route = file_route(world, 0)
    view = route_view(route, world.roads)
    line = np.array(view["line"])
    steps = np.linalg.norm(np.diff(line, axis=0), axis=1)
    assert (view["length_m"], len(view["instructions"])) == (1000.0, 3)
    # 4 m along the line: chords as long, shorter only across its four corners (the grid's
    # own and three turns) and at the end
    assert len(line) == 251 and np.all(steps <= ROUTE_VIEW_STEP_M + 0.1) and np.sum(steps < 3.9) == 5
    assert 990.0 < steps.sum() <= 1000.0
    full = route.polyline(world.roads)
    assert np.allclose(line[0], full[0], atol=0.05) and np.allclose(line[-1], full[-1], atol=0.05)
    for sent, ins in zip(view["instructions"], route.instructions):
        assert (sent["x_m"], sent["y_m"]) == (round(ins.point_m[0], 1), round(ins.point_m[1], 1))
        assert sent["yaw_deg"] == round(math.degrees(ins.yaw_rad), 1) and sent["label"] == ins.label


@pytest.mark.slow
def test_a_patrol_over_a_road_file_draws_its_route_instructions_and_track(page, patrols, grid_file, artifacts):
    hub = build_station(StationConfig(port=0, worlds=(grid_file,), models=("oracle",)),
                        map_view=patrols.map_of(grid_file), patrol_starter=patrols.start)
    station = start_station_thread(hub, port=0)
    try:
        page.goto(station.url)
        page.wait_for_function("window.station.state.authorised === true && window.station.state.map.kind === 'image'")
        page.fill("#patrol-world", grid_file)
        page.click("#patrol-start")
        page.wait_for_function("window.station.state.session.running === true", timeout=60_000)
        route = page.evaluate("window.station.state.route")
        assert route is not None and route["length_m"] == 1000.0 and len(route["instructions"]) == 3
        assert "route 1000 m with 3 instructions" in page.text_content("#session")
        page.wait_for_function("window.station.track.size > 30", timeout=30_000)
        # the drone took off at the route's start and flies along it
        track = page.evaluate("Array.from(window.station.track.xy.slice(0, 2 * window.station.track.size))")
        first, last = np.array(track[:2]), np.array(track[-2:])
        line = np.array(route["line"])
        assert np.linalg.norm(first - line[0]) < 10.0
        assert np.min(np.linalg.norm(line - last, axis=1)) < 10.0
        # drawn: the line on the track canvas, the three numbered instruction points on the overlay
        page.wait_for_function("document.getElementById('map-overlay').dataset.routeInstructions === '3'")
        assert page.get_attribute("#map-track", "data-route-points") == str(len(route["line"]))
        drawn = page.evaluate("window.station.overlay")
        assert drawn["route"]["points"] == len(route["line"])
        for (sx, sy), ins in zip(drawn["routeInstructions"], route["instructions"]):
            assert page.evaluate(f"toScreen({ins['x_m']}, {ins['y_m']})") == [sx, sy]
        # the first instruction turns active on the map as the drone nears it (~250 m: half a minute
        # in real time); the others wait
        page.wait_for_function("document.getElementById('map-overlay').dataset.routeStatus === 'active pending pending'",
                               timeout=150_000)
        page.screenshot(path=str(artifacts / "route_drawn.png"))
        page.click("#patrol-stop")
        page.wait_for_function("window.station.state.session.running === false", timeout=15_000)
        # the finished patrol's route stays drawn
        assert page.get_attribute("#map-track", "data-route-points") == str(len(route["line"]))
    finally:
        station.call(hub.mission.shutdown)
        station.stop()
