"""Non-finite numbers never become a command: the ramp and the controller hold instead."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from uavpatrol.control import safety
from uavpatrol.control.command import HOLD, Command
from uavpatrol.messages import Telemetry
from uavpatrol.control.config import ControllerConfig
from uavpatrol.control.controller import PatrolController
from uavpatrol.models.mixture import Mixture

NAN, INF = float("nan"), float("inf")
LONE = Mixture(np.array([1.0, 0.0, 0.0]), np.array([0.2, -0.5, 0.5]))


@pytest.mark.parametrize("target", [Command(NAN, 0.0, 0.0), Command(0.0, NAN, 0.0), Command(0.0, 0.0, NAN),
                                    Command(INF, 0.0, 0.0), Command(0.0, -INF, 0.0)])
def test_a_non_finite_target_is_a_hold_not_the_largest_step(target):
    moving = Command(4.0, 1.0, 0.2)
    assert safety.limit_acceleration(moving, target, ControllerConfig()) == HOLD


def test_finite_targets_still_ramp_by_one_period_of_acceleration():
    # 3 m/s^2, 4 m/s^2 and 3 rad/s^2 over 0.1 s
    step = safety.limit_acceleration(HOLD, Command(9.0, -9.0, 9.0), ControllerConfig())
    assert step.as_tuple() == pytest.approx((0.3, -0.4, 0.3))


def _patrol(prediction, steps=50):
    controller = PatrolController(ControllerConfig())
    controller.handle("start")
    return [controller.step(Telemetry.at_position(0.1 * i, (0.0, 0.0), math.pi / 2), prediction, 0.1 * i) for i in range(steps)]


@pytest.mark.parametrize("prediction", [
    SimpleNamespace(mixture=LONE, translation=NAN),  # flew sideways at 3 m/s before
    SimpleNamespace(mixture=Mixture(np.array([1.0, 0.0, 0.0]), np.array([NAN, -0.5, 0.5])), translation=0.0),
    SimpleNamespace(mixture=Mixture(np.array([NAN, NAN, NAN]), np.array([0.2, -0.5, 0.5])), translation=0.0),
    SimpleNamespace(mixture=Mixture(np.array([1.0, 0.0, 0.0]), np.array([0.2, -0.5, 0.5]), INF), translation=0.0),
])
def test_the_controller_holds_on_a_non_finite_prediction(prediction):
    steps = _patrol(prediction)
    assert all(s.command == HOLD for s in steps)
    assert steps[-1].mode == "hold: non-finite prediction"


def test_a_finite_prediction_after_nans_ramps_up_from_rest():
    controller = PatrolController(ControllerConfig())
    controller.handle("start")
    bad = SimpleNamespace(mixture=LONE, translation=NAN)
    for i in range(5):
        controller.step(Telemetry.at_position(0.1 * i, (0.0, 0.0), math.pi / 2), bad, 0.1 * i)
    good = controller.step(Telemetry.at_position(0.5, (0.0, 0.0), math.pi / 2), SimpleNamespace(mixture=LONE, translation=0.125),
                           0.5)
    assert good.command.as_tuple() == pytest.approx((0.3, 0.4, 0.1903996))
