"""The models shipped in the repository (``src/uavpatrol/assets``), trained by this pipeline.

``uavpatrolnet.onnx`` (+ ``.pt`` for fine-tuning, ``.json`` model card) is the default
policy of ``predict``, ``patrol``, ``fly`` and the demo; ``dronet`` and ``trailnet`` are the
baselines trained on the same data, ``resnet6`` the paper's Fig. 4 comparison network.
The model card (``docs/model-card.md``) gives the data and the command that reproduces them.
"""

from __future__ import annotations

from pathlib import Path

from uavpatrol.errors import UserError

ASSETS_DIR = Path(__file__).resolve().parent.parent / "assets"
SHIPPED = ("uavpatrolnet", "dronet", "trailnet", "resnet6")
DEFAULT_MODEL = ASSETS_DIR / "uavpatrolnet.onnx"
"""The model every command flies or predicts with when none is given."""


def shipped_model(name: str = "uavpatrolnet", suffix: str = ".onnx") -> Path:
    """Path of a shipped model file; UserError saying how to make one if it is missing."""
    if name not in SHIPPED:
        raise UserError(f"no shipped model {name!r}; shipped are {', '.join(SHIPPED)}")
    path = ASSETS_DIR / f"{name}{suffix}"
    if not path.is_file():
        raise UserError(f"the shipped model {path} is missing; train one with `uavpatrol train --model {name} "
                        f"--data DIR ... --out RUN` and export it with `uavpatrol export --model RUN --out {path}`")
    return path
