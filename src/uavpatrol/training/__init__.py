"""Training: losses, the epoch loop, checkpoints, logs, the run that ties them together."""
