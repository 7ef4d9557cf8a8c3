"""Evaluate two simple policies in ``uavpatrol/Patrol-v0`` through Gymnasium's standard API.

A uniformly random command and a constant one (5 m/s forward, straight on), three
30-second episodes each over world 0; prints each policy's mean return (metres flown
along the road, less off its centre) and how its episodes ended.

    .venv/bin/python examples/random_policy.py
"""

import gymnasium
import numpy as np

import uavpatrol  # noqa: F401  (registers uavpatrol/Patrol-v0)


def evaluate(env: gymnasium.Env, policy, episodes: int, seed: int) -> tuple[float, list[str]]:
    returns, endings = [], []
    for episode in range(episodes):
        observation, info = env.reset(seed=seed + episode)
        total, done = 0.0, False
        while not done:
            observation, reward, terminated, truncated, info = env.step(policy(observation))
            total += reward
            done = terminated or truncated
        returns.append(total)
        endings.append(info["end_reason"])
    return float(np.mean(returns)), endings


def main() -> None:
    env = gymnasium.make("uavpatrol/Patrol-v0", world=0, max_time_s=30.0)
    env.action_space.seed(0)
    policies = {
        "random": lambda observation: env.action_space.sample(),
        "constant 5 m/s ahead": lambda observation: np.array([5.0, 0.0, 0.0], np.float32),
    }
    for name, policy in policies.items():
        mean_return, endings = evaluate(env, policy, episodes=3, seed=0)
        print(f"{name}: mean return {mean_return:.1f} m, episodes ended by {endings}")
    env.close()


if __name__ == "__main__":
    main()
