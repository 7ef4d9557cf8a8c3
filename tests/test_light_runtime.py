"""The runtime without the training extra: with torch, onnx and tensorboard unimportable,
``predict`` runs on the shipped ONNX model and the training commands say which extra to install."""

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest

from uavpatrol.models.shipped import ASSETS_DIR, DEFAULT_MODEL

BLOCKER = '''
import sys

class TrainingExtraAbsent:
    """As if torch, onnx and tensorboard were not installed."""

    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("torch", "onnx", "tensorboard"):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None

sys.meta_path.insert(0, TrainingExtraAbsent())
'''


@pytest.fixture(scope="module")
def without_training_extra(tmp_path_factory):
    """``run(*argv)``: ``uavpatrol ARGV`` in a subprocess whose sitecustomize hides the training extra."""
    site = tmp_path_factory.mktemp("site")
    (site / "sitecustomize.py").write_text(BLOCKER)

    def run(*argv, code="from uavpatrol.cli.main import main; raise SystemExit(main())"):
        return subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, timeout=120,
                              env={"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin"})

    return run


def test_the_blocker_hides_torch(without_training_extra):
    result = without_training_extra(code="import torch")
    assert result.returncode == 1 and "ModuleNotFoundError: No module named 'torch'" in result.stderr


def test_predict_runs_on_the_shipped_onnx_model_without_torch(without_training_extra, tmp_path):
    frame = tmp_path / "frame.png"
    image = np.full((1080, 1920, 3), 90, np.uint8)
    image[:, 860:1060] = 150  # a light road up the middle of a dark field
    cv2.imwrite(str(frame), image)
    probe = ("import sys; from uavpatrol.cli.main import main; code = main(); "
             "print('loaded:', sorted(m for m in ('torch', 'onnx', 'tensorboard') if m in sys.modules)); "
             "raise SystemExit(code)")
    result = without_training_extra("predict", "--json", str(frame), code=probe)
    assert result.returncode == 0, result.stderr
    record_line, loaded = result.stdout.strip().splitlines()
    record = json.loads(record_line)
    assert record["image"] == str(frame) and set(record) == {"image", "mixture", "candidates", "direction",
                                                              "translation"}
    assert loaded == "loaded: []" and DEFAULT_MODEL.suffix == ".onnx"


@pytest.mark.parametrize("argv, command", [
    (("train", "--data", "d", "--out", "r"), "uavpatrol train"),
    (("export", "--model", "run", "--out", "m.onnx"), "uavpatrol export"),
    (("bench", "infer", "--no-record"), "uavpatrol bench infer"),
])
def test_a_training_command_says_in_one_line_which_extra_to_install(without_training_extra, argv, command):
    result = without_training_extra(*argv)
    assert result.returncode == 2 and result.stdout == ""
    assert result.stderr.startswith(f"uavpatrol: error: {command} needs the training extra: "
                                    "pip install 'uavpatrol[train]' (") and result.stderr.count("\n") == 1


def test_a_pt_model_without_torch_names_the_extra_and_the_onnx_alternative(without_training_extra, tmp_path):
    frame = tmp_path / "frame.png"
    cv2.imwrite(str(frame), np.zeros((108, 192, 3), np.uint8))
    result = without_training_extra("predict", "--model", str(ASSETS_DIR / "uavpatrolnet.pt"), str(frame))
    assert result.returncode == 2 and result.stderr.count("\n") == 1
    assert "is a PyTorch checkpoint, which needs the training extra (torch is not installed): " \
           "pip install 'uavpatrol[train]'; or give its .onnx export" in result.stderr
