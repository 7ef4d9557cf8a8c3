"""The Python API: the names ``uavpatrol`` exports resolve, lazily, without importing torch."""

import json
import subprocess
import sys

import pytest

import uavpatrol

EXPECTED = {
    "Predictor": "uavpatrol.models.predictor",
    "label_video": "uavpatrol.labeling.pipeline",
    "load_world": "uavpatrol.sim.world",
    "PatrolEnv": "uavpatrol.sim.env",
    "EnvConfig": "uavpatrol.sim.env",
    "StartPose": "uavpatrol.sim.env",
    "fly": "uavpatrol.runtime.flight",
    "FlightPlan": "uavpatrol.runtime.flight",
    "open_link": "uavpatrol.runtime.flight",
    "Pilot": "uavpatrol.runtime.pilot",
}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_each_exported_name_is_the_object_of_its_module(name):
    value = getattr(uavpatrol, name)
    assert value.__module__ == EXPECTED[name] and value.__doc__
    assert name in uavpatrol.__all__ and name in dir(uavpatrol)


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'Predicter'"):
        uavpatrol.Predicter  # noqa: B018


def test_import_uavpatrol_is_light_and_registers_the_env():
    probe = ("import json, sys, uavpatrol, gymnasium; "
             "print(json.dumps({'heavy': sorted(m for m in ('torch', 'cv2', 'onnxruntime', 'uavpatrol.sim.env') "
             "if m in sys.modules), 'registered': 'uavpatrol/Patrol-v0' in gymnasium.registry}))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    assert json.loads(out) == {"heavy": [], "registered": True}
