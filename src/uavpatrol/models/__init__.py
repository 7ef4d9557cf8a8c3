"""UAVPatrolNet, its baselines, and the mixture-density maths they share."""
