"""uavpatrol: drone road patrolling learned from videos of a human navigator.

The objects a script uses, importable from here (each loads its module on first use, so
``import uavpatrol`` imports neither torch nor OpenCV; docs/python-api.md has an example
of each):

- :class:`Predictor` (:mod:`uavpatrol.models.predictor`): a trained model (``.onnx`` or
  ``.pt``) that turns BGR frames into road predictions.
- :func:`label_video` (:mod:`uavpatrol.labeling.pipeline`): a navigator video to a
  labelled dataset folder.
- :func:`load_world` (:mod:`uavpatrol.sim.world`): a simulator world from a seed or a road file.
- :class:`PatrolEnv`, :class:`EnvConfig`, :class:`StartPose` (:mod:`uavpatrol.sim.env`):
  the closed-loop simulator, a :class:`gymnasium.Env`.
- :func:`fly`, :class:`FlightPlan`, :func:`open_link` (:mod:`uavpatrol.runtime.flight`) and
  :class:`Pilot` (:mod:`uavpatrol.runtime.pilot`): a flight over a drone link, as
  ``uavpatrol fly`` runs it, and the per-tick decision-maker inside it.

Importing the package registers ``uavpatrol/Patrol-v0`` with Gymnasium
(:mod:`uavpatrol.sim.gym`; at once if gymnasium is loaded, else as it is imported, so that
``import uavpatrol`` does not load numpy): ``gymnasium.make("uavpatrol/Patrol-v0", world=0)``.
"""

from importlib import import_module

from uavpatrol.sim.gym import register_when_imported as _register_with_gymnasium

__version__ = "0.1.0"

_EXPORTS = {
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
__all__ = ["__version__", *_EXPORTS]

_register_with_gymnasium()


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'uavpatrol' has no attribute {name!r}")
    value = getattr(import_module(_EXPORTS[name]), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted([*globals(), *_EXPORTS])
