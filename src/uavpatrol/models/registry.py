"""Every model by name: ``build(name, **explicit args)`` and the arguments that rebuild it."""

from __future__ import annotations

import dataclasses

from torch import nn

from uavpatrol.models.dronet import DroNet, DroNetConfig
from uavpatrol.models.resnet6 import ResNet6, ResNet6Config
from uavpatrol.models.trailnet import TrailNet, TrailNetConfig
from uavpatrol.models.uavpatrolnet import UAVPatrolNet, UAVPatrolNetConfig

MODELS: dict[str, tuple[type, type]] = {
    "uavpatrolnet": (UAVPatrolNet, UAVPatrolNetConfig),
    "dronet": (DroNet, DroNetConfig),
    "trailnet": (TrailNet, TrailNetConfig),
    "resnet6": (ResNet6, ResNet6Config),
}


def model_names() -> list[str]:
    return list(MODELS)


def build_config(name: str, **args):
    """The validated config dataclass of model ``name``; lists in ``args`` become tuples
    (so a config read back from JSON rebuilds the same model).

    Raises ValueError for an unknown name or argument, or an invalid value.
    """
    if name not in MODELS:
        raise ValueError(f"unknown model {name!r}; choose from {', '.join(MODELS)}")
    config_cls = MODELS[name][1]
    known = {f.name for f in dataclasses.fields(config_cls)}
    unknown = sorted(set(args) - known)
    if unknown:
        raise ValueError(f"model {name} has no argument(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}")
    return config_cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in args.items()})


def build(name: str, **args) -> nn.Module:
    """A freshly initialised model ``name`` built from explicit arguments (see its config)."""
    config = build_config(name, **args)
    return MODELS[name][0](config)


def model_args(model: nn.Module) -> dict:
    """The explicit arguments (JSON-able) that rebuild ``model`` with :func:`build`."""
    return dataclasses.asdict(model.config)


def model_name(model: nn.Module) -> str:
    for name, (model_cls, _) in MODELS.items():
        if type(model) is model_cls:
            return name
    raise ValueError(f"{type(model).__name__} is not a registered model")
