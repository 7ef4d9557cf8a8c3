import math

import numpy as np
import pytest

from uavpatrol.policy.oracle import OracleConfig, OraclePolicy
from uavpatrol.sim.roads import Road, RoadNetwork


def cross_network():
    """An X-intersection at the origin, arms 200 m long to the W, E, N and S."""
    nodes = {0: np.array([0.0, 0.0]), 1: np.array([-200.0, 0.0]), 2: np.array([200.0, 0.0]),
             3: np.array([0.0, 200.0]), 4: np.array([0.0, -200.0])}
    roads = [Road(1, 1, 0, np.array([nodes[1], nodes[0]]), 8.0)] + [
        Road(i, 0, i, np.array([nodes[0], nodes[i]]), 8.0) for i in (2, 3, 4)]
    return RoadNetwork(nodes, roads)


def test_pursuit_and_translation_on_a_straight_road():
    oracle = OraclePolicy(cross_network())
    pred = oracle.predict(-100.0, 2.0, 0.0)  # 2 m left (north) of an eastbound road
    assert pred.mixture.means == pytest.approx([math.atan2(-2.0, 20.0) / (math.pi / 2)])
    assert pred.translation == pytest.approx(2.0 / 6.0)  # the road lies to the right
    flipped = oracle.predict(-100.0, 2.0, math.pi)  # westbound: the road lies to the left
    assert flipped.translation == pytest.approx(-2.0 / 6.0)
    assert flipped.mixture.means == pytest.approx([-math.atan2(-2.0, 20.0) / (math.pi / 2)])


def test_junction_shows_every_road_ahead_and_none_behind():
    oracle = OraclePolicy(cross_network())
    assert oracle.predict(-30.0, 0.0, 0.0).mixture.means == pytest.approx([0.0])  # 30 m off: the road
    near = oracle.predict(-8.0, 0.0, 0.0).mixture  # within 10 m: east, north, south; not west
    assert sorted(near.means) == pytest.approx([-0.98, 0.0, 0.98])
    assert list(near.weights) == [1.0, 1.0, 1.0]
    turned = oracle.predict(0.0, 5.0, math.radians(50)).mixture  # half-way into the left turn
    assert sorted(turned.means) == pytest.approx([-50 / 90, 40 / 90])


def test_config_validation():
    with pytest.raises(ValueError):
        OracleConfig(lookahead_m=0.0)
