"""Closed-loop patrols in the simulator: routes, the runner, scores, reports."""
