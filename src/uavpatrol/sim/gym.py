"""``uavpatrol/Patrol-v0``: :class:`~uavpatrol.sim.env.PatrolEnv` for ``gymnasium.make``.

``gymnasium.make("uavpatrol/Patrol-v0", world=0, render_mode=None, **config)`` (registered
on ``import uavpatrol``): ``world`` is a procedural world's seed (0-999 for training and
tuning, 1000 and up for held-out evaluation), a road file path, or a
:class:`~uavpatrol.sim.world.World`; the other keywords are :class:`~uavpatrol.sim.env.EnvConfig`
fields (``route_min_length_m`` sets the random route's length, ``max_time_s`` the
episode's, ``altitude_m`` the camera's height, ``observation_order`` ``"rgb"`` or ``"bgr"``).
Where an episode starts is a reset option: ``env.reset(seed=1, options={"start": {"road_id": 3}})``.

Importing gymnasium loads numpy (half a second), which ``import uavpatrol`` (and so every
``uavpatrol --help``) must not pay: :func:`register_when_imported` registers the id now if
gymnasium is loaded already, else at the moment it is imported.
"""

from __future__ import annotations

import importlib.abc
import importlib.util
import sys

PATROL_ENV_ID = "uavpatrol/Patrol-v0"


def make_patrol_env(world=0, render_mode: str | None = None, **config):
    """A :class:`~uavpatrol.sim.env.PatrolEnv` over ``world`` (seed, road file path or World)
    with ``EnvConfig(**config)``. UserError for a world that cannot be loaded (its message
    says why), TypeError for a keyword that is not an EnvConfig field, ValueError for a bad value."""
    from uavpatrol.sim.env import EnvConfig, PatrolEnv
    from uavpatrol.sim.world import World, load_world

    return PatrolEnv(world if isinstance(world, World) else load_world(world), EnvConfig(**config), render_mode)


def register() -> None:
    """Register :data:`PATROL_ENV_ID` with Gymnasium (once; again is a no-op)."""
    import gymnasium

    if PATROL_ENV_ID not in gymnasium.registry:
        gymnasium.register(id=PATROL_ENV_ID, entry_point=f"{__name__}:make_patrol_env")


class _RegisterOnGymnasiumImport(importlib.abc.MetaPathFinder):
    """An import hook that lets gymnasium load as usual, then calls :func:`register`."""

    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            return None
        load = spec.loader.exec_module

        def load_and_register(module):
            load(module)
            register()

        spec.loader.exec_module = load_and_register
        return spec


def register_when_imported() -> None:
    """Register :data:`PATROL_ENV_ID` now if gymnasium is imported, else when it is."""
    if "gymnasium" in sys.modules:
        register()
    elif not any(isinstance(finder, _RegisterOnGymnasiumImport) for finder in sys.meta_path):
        sys.meta_path.insert(0, _RegisterOnGymnasiumImport())
