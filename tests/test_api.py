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


@pytest.mark.parametrize("imports", ["import uavpatrol; import gymnasium", "import gymnasium; import uavpatrol"])
def test_import_uavpatrol_is_light_and_registers_the_env_in_either_order(imports):
    """Gymnasium (and numpy with it) loads only when the user imports it; the id is there either way."""
    light = ("import sys, uavpatrol; "
             "print(sorted(m for m in ('numpy', 'torch', 'cv2', 'gymnasium', 'uavpatrol.sim.env') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", light], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
    probe = f"{imports}; import json, sys; print(json.dumps(['uavpatrol/Patrol-v0' in gymnasium.registry, 'torch' in sys.modules]))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    assert json.loads(out) == [True, False]
