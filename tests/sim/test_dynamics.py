import math

import pytest

from uavpatrol.sim.dynamics import DroneState, DynamicsConfig, step

CFG = DynamicsConfig(velocity_time_constant_s=0.5, yaw_rate_time_constant_s=0.25)


def run(command, seconds, state=None, dt=0.1):
    state = state or DroneState(10.0, 20.0, 60.0, math.radians(30.0))
    for _ in range(round(seconds / dt)):
        state = step(CFG, state, command, dt)
    return state


def test_forward_command_reaches_its_speed_after_the_lag_along_the_heading():
    after_one_tau = run((4.0, 0.0, 0.0), 0.5)
    assert after_one_tau.forward_mps == pytest.approx(4.0 * (1 - math.exp(-1)), rel=1e-9)
    start = run((4.0, 0.0, 0.0), 5.0)  # 10 time constants: at speed
    assert start.forward_mps == pytest.approx(4.0, rel=1e-4)
    later = run((4.0, 0.0, 0.0), 2.0, state=start)
    moved = (later.x_m - start.x_m, later.y_m - start.y_m)
    assert math.hypot(*moved) == pytest.approx(8.0, rel=1e-4)
    assert math.atan2(moved[1], moved[0]) == pytest.approx(math.radians(30.0), abs=1e-9)


def test_distance_covered_during_the_lag_is_exact():
    state = run((4.0, 0.0, 0.0), 1.0, dt=0.1)
    tau = 0.5
    expected = 4.0 * (1.0 - tau * (1 - math.exp(-1.0 / tau)))  # integral of 4 (1 - exp(-t/tau))
    assert math.hypot(state.x_m - 10.0, state.y_m - 20.0) == pytest.approx(expected, rel=1e-9)


def test_positive_yaw_rate_turns_left_and_right_command_moves_right():
    turned = run((0.0, 0.0, 0.5), 3.0)
    assert turned.yaw_rad > math.radians(30.0) + 1.0
    slid = run((0.0, 2.0, 0.0), 5.0, state=DroneState(0.0, 0.0, 60.0, math.pi / 2))  # facing north
    assert slid.x_m > 9.0 and abs(slid.y_m) < 1e-9  # right of north is east


def test_commands_are_clipped_to_the_limits():
    fast = run((50.0, -50.0, 10.0), 6.0)
    assert fast.forward_mps == pytest.approx(CFG.max_forward_mps, rel=1e-4)
    assert fast.right_mps == pytest.approx(-CFG.max_right_mps, rel=1e-4)
    assert fast.yaw_rate_rps == pytest.approx(CFG.max_yaw_rate_rps, rel=1e-4)
    with pytest.raises(ValueError, match="finite"):
        step(CFG, DroneState(0.0, 0.0, 60.0, 0.0), (math.nan, 0.0, 0.0), 0.1)
