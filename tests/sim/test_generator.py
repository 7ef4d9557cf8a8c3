"""Procedural road networks: properties over several seeds."""

import math
from collections import Counter

import numpy as np
import pytest

from uavpatrol.sim.generator import GeneratorConfig, angle_between, curved_polyline, generate_road_network, junction_kind

SEEDS = (0, 1, 2, 3, 4, 5)


@pytest.fixture(scope="module")
def networks():
    return {seed: generate_road_network(seed) for seed in SEEDS}


def components(net):
    adjacency = {n: set() for n in net.nodes}
    for r in net.roads:
        adjacency[r.start_node].add(r.end_node)
        adjacency[r.end_node].add(r.start_node)
    seen, count = set(), 0
    for start in adjacency:
        if start in seen:
            continue
        count += 1
        stack = [start]
        seen.add(start)
        while stack:
            for nb in adjacency[stack.pop()] - seen:
                seen.add(nb)
                stack.append(nb)
    return count


def proper_crossings(p, q):
    """Number of segment pairs of polylines p and q crossing strictly inside both."""
    if np.any(p.max(0) < q.min(0)) or np.any(q.max(0) < p.min(0)):
        return 0
    a0, d1 = p[:-1, None, :], np.diff(p, axis=0)[:, None, :]
    b0, d2 = q[None, :-1, :], np.diff(q, axis=0)[None, :, :]
    r = b0 - a0
    den = d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (r[..., 0] * d2[..., 1] - r[..., 1] * d2[..., 0]) / den
        u = (r[..., 0] * d1[..., 1] - r[..., 1] * d1[..., 0]) / den
    eps = 1e-6
    return int(np.sum((np.abs(den) > 1e-12) & (t > eps) & (t < 1 - eps) & (u > eps) & (u < 1 - eps)))


def longest_route(net, min_junctions=3, want_m=1000.0):
    """A simple path (no node twice) of >= want_m with >= min_junctions inner junctions, by DFS."""
    junctions = set(net.junctions())
    best = (0.0, 0)
    for start in sorted(net.dead_ends() + net.junctions())[:12]:
        stack = [(start, (start,), 0.0)]
        while stack:
            node, path, length = stack.pop()
            inner = sum(n in junctions for n in path[1:-1])
            if length >= want_m and inner >= min_junctions:
                return length, inner
            best = max(best, (length, inner))
            for br in net.branches(node):
                if br.other_node not in path and len(path) < 12:
                    stack.append((br.other_node, path + (br.other_node,), length + net.road(br.road_id).length_m))
    return best


def test_networks_are_connected_and_inside_the_world(networks):
    for seed, net in networks.items():
        assert components(net) == 1, seed
        xmin, ymin, xmax, ymax = net.bounds_m
        assert -750 <= xmin and xmax <= 750 and -750 <= ymin and ymax <= 750
        assert 10_000 < net.total_length_m < 30_000, (seed, net.total_length_m)


def test_junction_angles_widths_and_no_crossings(networks):
    for seed, net in networks.items():
        for node in net.nodes:
            headings = [b.heading_rad for b in net.branches(node)]
            for i in range(len(headings)):
                for j in range(i + 1, len(headings)):
                    assert math.degrees(angle_between(headings[i], headings[j])) >= 30.0, (seed, node)
        widths = [r.width_m for r in net.roads]
        assert 2.0 <= min(widths) <= 2.5 and 21.0 <= max(widths) <= 25.0, seed
        roads = net.roads
        for i in range(len(roads)):
            for j in range(i + 1, len(roads)):
                assert proper_crossings(roads[i].points_m, roads[j].points_m) == 0, (seed, i, j)


def test_junction_kinds_surfaces_and_curves_across_seeds(networks):
    kinds, surfaces = Counter(), Counter()
    for net in networks.values():
        kinds.update(junction_kind(net, n) for n in net.nodes)
        surfaces.update(r.surface for r in net.roads)
        assert any(r.sidewalk_m > 0 and r.kerb for r in net.roads)
        assert any(len(r.points_m) > 10 for r in net.roads)  # curves
    assert min(kinds[k] for k in ("T", "X", "Y", "dead_end")) >= 10, kinds
    assert set(surfaces) == {"asphalt", "concrete", "paving", "dirt", "gravel"}


def test_every_world_has_a_1km_route_through_3_junctions(networks):
    for seed, net in networks.items():
        length, inner = longest_route(net)
        assert length >= 1000.0 and inner >= 3, (seed, length, inner)


def test_same_seed_same_network_and_different_seeds_differ(networks):
    again = generate_road_network(3)
    ref = networks[3]
    assert len(again.roads) == len(ref.roads)
    for a, b in zip(again.roads, ref.roads):
        assert np.array_equal(a.points_m, b.points_m) and (a.width_m, a.surface) == (b.width_m, b.surface)
    assert not np.array_equal(networks[0].roads[0].points_m, networks[1].roads[0].points_m)


def test_curve_radius_varies_and_ends_straight():
    pts = curved_polyline((0.0, 0.0), (200.0, 0.0), 20.0, 8.0, step_m=1.0)
    d = np.diff(pts, axis=0)
    turn = np.abs(np.diff(np.unwrap(np.arctan2(d[:, 1], d[:, 0]))))  # rad per metre = 1 / radius
    assert turn[:3].max() < 1e-3 and turn[-3:].max() < 1e-3  # no curvature at the ends
    assert 80.0 < 1.0 / turn.max() < 100.0  # tightest radius [m]
    assert 1.0 / turn[120] > 1000.0  # nearly straight where the bend reverses (S-curve)
    assert pts[0].tolist() == [0.0, 0.0] and pts[-1] == pytest.approx([200.0, 0.0])


def test_bad_seed_and_config_rejected():
    with pytest.raises(ValueError, match="seed"):
        generate_road_network(-1)
    with pytest.raises(ValueError, match="world size"):
        GeneratorConfig(size_m=10.0)
