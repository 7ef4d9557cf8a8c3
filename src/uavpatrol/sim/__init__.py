"""The built-in world simulator: roads, ground, camera footage, navigator, tracking drone, env."""
