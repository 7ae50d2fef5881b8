"""Peer timing for 13.9.1 and 13.9.3: the chapter's Python loops, timed on this machine.

The loops below restate the chapter's semantics (NumPy draws, sample-average bandit learners,
the 5x5 shaping Q-learner) without its plotting. Run with the fixture venv:

    OMP_NUM_THREADS=1 tools/.venv/bin/python tools/peers/s13_09_exploration.py

It prints one JSON object: seconds per 1000-pull bandit run for each chapter strategy and
seconds per 500-episode shaping run for each learner (median of several repetitions).
"""

import json
import statistics
import time

import numpy as np
from record import record

MEANS = [0.1, 0.5, 0.9, 0.3, 0.7]


def bandit_run(strategy, rng, pulls=1000):
    k = len(MEANS)
    q = np.zeros(k)
    counts = np.zeros(k)
    eps = 0.1
    regret = 0.0
    for t in range(1, pulls + 1):
        if strategy == "epsilon_greedy":
            arm = rng.integers(k) if rng.random() < eps else int(np.argmax(q))
            eps *= 0.995
        else:
            tau = 5.0 / np.log(t + 1)
            p = np.exp(q / tau) / np.sum(np.exp(q / tau))
            arm = rng.choice(k, p=p)
        r = rng.normal(MEANS[arm], 1.0)
        counts[arm] += 1
        q[arm] += (r - q[arm]) / counts[arm]
        regret += max(MEANS) - MEANS[arm]
    return regret


def shaping_run(shaped, rng, episodes=500, alpha=0.1, gamma=0.99, epsilon=0.1):
    size, goal = 5, (4, 4)
    q = np.zeros((size, size, 4))
    for _ in range(episodes):
        state, done = (0, 0), False
        while not done:
            action = rng.integers(4) if rng.random() < epsilon else int(np.argmax(q[state]))
            x, y = state
            if action == 0:
                y = min(y + 1, size - 1)
            elif action == 1:
                y = max(y - 1, 0)
            elif action == 2:
                x = max(x - 1, 0)
            else:
                x = min(x + 1, size - 1)
            nxt = (x, y)
            done = nxt == goal
            reward = 1.0 if done else -1.0
            if shaped:
                phi = -np.sum(np.abs(np.array(state) - np.array(goal)))
                phi_next = -np.sum(np.abs(np.array(nxt) - np.array(goal)))
                reward += gamma * phi_next - phi
            q[state[0], state[1], action] += alpha * (
                reward + gamma * np.max(q[nxt]) - q[state[0], state[1], action]
            )
            state = nxt
    return q


def timed(fn, reps):
    out = []
    for i in range(reps):
        rng = np.random.default_rng(i)
        t0 = time.perf_counter()
        fn(rng)
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


if __name__ == "__main__":
    result = {
        "numpy": np.__version__,
        "bandit_epsilon_greedy_s_per_run": timed(lambda r: bandit_run("epsilon_greedy", r), 20),
        "bandit_softmax_s_per_run": timed(lambda r: bandit_run("softmax", r), 20),
        "shaping_baseline_s_per_run": timed(lambda r: shaping_run(False, r), 5),
        "shaping_shaped_s_per_run": timed(lambda r: shaping_run(True, r), 5),
    }
    print(json.dumps(result, indent=2))
    record(
        "13.9",
        [
            ("bandit_1000_pulls/epsilon_greedy", result["bandit_epsilon_greedy_s_per_run"], "one 1,000-pull run"),
            ("bandit_1000_pulls/softmax", result["bandit_softmax_s_per_run"], "one 1,000-pull run"),
            ("shaping_500_episodes/baseline", result["shaping_baseline_s_per_run"], "one 500-episode learner"),
            ("shaping_500_episodes/shaped", result["shaping_shaped_s_per_run"], "one 500-episode learner"),
        ],
    )
