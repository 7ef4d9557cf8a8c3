"""Small hand-built road networks for the simulator tests."""

import math

import numpy as np

from uavpatrol.sim.roads import Road, RoadNetwork


def straight_network(heading_rad: float = 0.0, length_m: float = 400.0, width_m: float = 8.0) -> RoadNetwork:
    end = (length_m * math.cos(heading_rad), length_m * math.sin(heading_rad))
    return RoadNetwork({0: (0.0, 0.0), 1: end}, [Road(0, 0, 1, np.array([(0.0, 0.0), end]), width_m)])


def cross_network(arm_m: float = 100.0, width_m: float = 8.0) -> RoadNetwork:
    """An X-junction (node 0) with four dead-end arms: east 1, west 2, north 3, south 4."""
    nodes = {0: (0.0, 0.0), 1: (arm_m, 0.0), 2: (-arm_m, 0.0), 3: (0.0, arm_m), 4: (0.0, -arm_m)}
    roads = [Road(i, 0, i, np.array([nodes[0], nodes[i]]), width_m=width_m) for i in range(1, 5)]
    return RoadNetwork(nodes, roads)


def ring_network(radius_m: float = 40.0, points: int = 720, width_m: float = 6.0) -> RoadNetwork:
    """A closed circular road walked counter-clockwise from (radius, 0) (start -> end)."""
    t = np.linspace(0.0, 2 * math.pi, points + 1)
    pts = np.stack([radius_m * np.cos(t), radius_m * np.sin(t)], axis=1)
    pts[-1] = pts[0]
    return RoadNetwork({0: tuple(pts[0])}, [Road(0, 0, 0, pts, width_m)])


def corner_network(arm_m: float = 100.0) -> RoadNetwork:
    """An L-corner where two kinds of road meet: asphalt from node 0 (west) east to the
    corner (node 1, the origin), concrete north from there to node 2, which the same
    concrete road goes straight on from (a node of degree 2 that is no bend) to node 3."""
    nodes = {0: (-arm_m, 0.0), 1: (0.0, 0.0), 2: (0.0, arm_m), 3: (0.0, 2 * arm_m)}
    roads = [Road(0, 0, 1, np.array([nodes[0], nodes[1]]), 7.0, surface="asphalt"),
             Road(1, 1, 2, np.array([nodes[1], nodes[2]]), 10.0, surface="concrete"),
             Road(2, 2, 3, np.array([nodes[2], nodes[3]]), 10.0, surface="concrete")]
    return RoadNetwork(nodes, roads)
