import pytest


@pytest.fixture(scope="session")
def world():
    """World 0 (a training seed), loaded once: its first env reset builds the ground tiles."""
    from uavpatrol.sim.world import load_world

    return load_world(0)
