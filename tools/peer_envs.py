#!/usr/bin/env python3
"""Time Gymnasium 1.2.3's step for the envs that benches/envs.rs times, on the same machine.

    tools/.venv/bin/python tools/peer_envs.py

Same protocol as the Rust bench: envs from gym.make (with their TimeLimit and checker
wrappers, as the chapter uses them), uniformly random actions drawn before the timed loop,
reset at the end of each episode. Prints steps per second (best of 5 runs of 20,000 steps).
"""

import os
import sys
import time

import gymnasium as gym
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "peers"))
from record import record  # noqa: E402

STEPS = 20_000
ENVS = ["CartPole-v1", "MountainCar-v0", "Pendulum-v1", "Taxi-v3", "CliffWalking-v1", "Blackjack-v1"]


def actions(env, rng):
    space = env.action_space
    if isinstance(space, gym.spaces.Discrete):
        return [int(a) for a in rng.integers(space.n, size=STEPS)]
    return [np.array([a], dtype=np.float32) for a in rng.uniform(-2.0, 2.0, size=STEPS)]


def time_env(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    acts = actions(env, np.random.default_rng(0))
    best = float("inf")
    for _ in range(5):
        t = time.perf_counter()
        for a in acts:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()
        best = min(best, time.perf_counter() - t)
    return STEPS / best


# benches/envs.rs times 10,000 steps per iteration.
BENCH_STEPS = 10_000


def main():
    print(f"gymnasium {gym.__version__}, numpy {np.__version__}")
    timings = []
    for env_id in ENVS:
        rate = time_env(env_id)
        print(f"{env_id:16} {rate:12.0f} steps/s")
        timings.append((f"env_step/{env_id}", BENCH_STEPS / rate, "10,000 random-action steps"))
    print("wrote", record("envs", timings))


if __name__ == "__main__":
    main()
