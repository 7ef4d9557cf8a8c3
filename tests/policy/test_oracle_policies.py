"""The oracle policies: the road-map oracle at the reported pose (flights) and at the true pose (patrols)."""
import math

import numpy as np
import pytest

from uavpatrol.policy.oracle import OraclePolicy
from uavpatrol.messages import Telemetry
from uavpatrol.policy.oracle import TelemetryOraclePolicy
from uavpatrol.sim.roads import Road, RoadNetwork


def east_west_road():
    nodes = {0: np.array([-200.0, 0.0]), 1: np.array([200.0, 0.0])}
    return RoadNetwork(nodes, [Road(0, 0, 1, np.array([nodes[0], nodes[1]]), 8.0)])


def test_the_runtime_oracle_sees_the_reported_pose_through_control_oracle():
    policy = TelemetryOraclePolicy(OraclePolicy(east_west_road()))
    frame = np.zeros((225, 400, 3), np.uint8)
    reported = Telemetry(time_s=1.0, x_m=-100.0, y_m=2.0, altitude_m=60.0, yaw_rad=0.0, forward_mps=5.0,
                         right_mps=0.0)
    pred = policy.predict(frame, reported)
    # 2 m north of the eastbound road: aim 20 m ahead at the centre line, the road lies right
    assert list(pred.mixture.means) == pytest.approx([math.atan2(-2.0, 20.0) / (math.pi / 2)])
    assert pred.translation == pytest.approx(2.0 / 6.0)
    with pytest.raises(ValueError, match="needs the drone's telemetry"):
        policy.predict(frame, None)
