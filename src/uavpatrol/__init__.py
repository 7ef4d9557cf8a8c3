"""uavpatrol: drone road patrolling learned from videos of a human navigator."""
__version__ = "0.1.0"
