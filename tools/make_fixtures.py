#!/usr/bin/env python3
"""Record Gymnasium 1.2.3 trajectories into tests/fixtures/*.json for tests/suite/env_fidelity.rs.

Setup (the venv is gitignored):

    python3 -m venv tools/.venv
    tools/.venv/bin/pip install gymnasium==1.2.3 numpy==2.2.6
    tools/.venv/bin/python tools/make_fixtures.py

Every env gets random-action episodes from a seeded generator plus scripted policies that reach
its rare branches. For each episode the file holds the internal start state (Blackjack: the
card sequence dealt), and for every step the action, the observation, reward, flags and the
full internal state after the step (f64 values written with repr, which round-trips exactly;
float32 observations as the exact f64 of the float32). CI never runs this script.
"""

import json
import os
import sys

import gymnasium as gym
import numpy as np

PINNED = {"gymnasium": "1.2.3", "numpy": "2.2.6"}
OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "fixtures")


def check_versions():
    found = {"gymnasium": gym.__version__, "numpy": np.__version__}
    if found != PINNED:
        sys.exit(f"need {PINNED}, found {found}")


def obs_json(obs):
    if isinstance(obs, (int, np.integer)):
        return int(obs)
    if isinstance(obs, tuple):
        return [int(v) for v in obs]
    return [float(v) for v in np.asarray(obs)]


def state_json(env_id, u):
    if env_id == "Blackjack-v1":
        return {"player": [int(c) for c in u.player], "dealer": [int(c) for c in u.dealer]}
    if env_id in ("Taxi-v3", "CliffWalking-v1"):
        return int(u.s)
    return [float(v) for v in u.state]


def record(env_id, policy_name, policy, seed, max_steps=None, **make_kwargs):
    """One episode of `policy(obs, unwrapped_env, rng) -> action` from reset(seed)."""
    env = gym.make(env_id, **make_kwargs)
    rng = np.random.default_rng(seed + 1000)
    obs, _ = env.reset(seed=seed)
    u = env.unwrapped
    episode = {
        "policy": policy_name,
        "seed": seed,
        "start_state": state_json(env_id, u),
        "start_obs": obs_json(obs),
        "steps": [],
    }
    while True:
        action = policy(obs, u, rng)
        obs, reward, terminated, truncated, _ = env.step(action)
        if isinstance(action, np.ndarray):
            action_j = float(action[0])
        else:
            action_j = int(action)
        episode["steps"].append(
            {
                "action": action_j,
                "obs": obs_json(obs),
                "reward": float(reward),
                "terminated": bool(terminated),
                "truncated": bool(truncated),
                "state": state_json(env_id, u),
            }
        )
        if terminated or truncated:
            break
        if max_steps is not None and len(episode["steps"]) >= max_steps:
            break
    if env_id == "Blackjack-v1":
        # Gymnasium deals dealer[0:2], player[0:2], then the player's hits, then the dealer's
        # draws (all hits come before the stick).
        episode["cards"] = u.dealer[:2] + u.player[:2] + u.player[2:] + u.dealer[2:]
        episode["cards"] = [int(c) for c in episode["cards"]]
    env.close()
    return episode


def random_discrete(n):
    return lambda obs, u, rng: int(rng.integers(n))


def random_torque(obs, u, rng):
    return rng.uniform(-2.0, 2.0, size=(1,)).astype(np.float32)


def write(env_id, episodes, max_episode_steps):
    path = os.path.join(OUT, env_id.replace("-", "_").lower() + ".json")
    data = {
        "env": env_id,
        "versions": PINNED,
        "max_episode_steps": max_episode_steps,
        "episodes": episodes,
    }
    with open(path, "w") as f:
        json.dump(data, f, separators=(",", ":"))
    n = sum(len(e["steps"]) for e in episodes)
    print(f"{path}: {len(episodes)} episodes, {n} steps, {os.path.getsize(path)} bytes")


# ---------------------------------------------------------------- policies for rare branches


def cartpole_balance(obs, u, rng):
    # A linear controller on the f64 state: balances for 500 steps (truncation).
    x, x_dot, th, th_dot = u.state
    return int(th + 0.5 * th_dot + 0.01 * x + 0.05 * x_dot > 0)


def cartpole_drift(obs, u, rng):
    # Balances while drifting right, so the episode ends on the cart position.
    x, x_dot, th, th_dot = u.state
    return int(th + 0.5 * th_dot - 0.02 > 0)


def mountain_pump(obs, u, rng):
    # Push with the velocity: pumps energy, hits the left wall, then reaches the flag.
    return 2 if u.state[1] >= 0 else 0


def mountain_left(obs, u, rng):
    return 0


def pendulum_pump(obs, u, rng):
    # Full torque along the motion: spins up past the speed clip.
    return np.array([2.0 if u.state[1] >= 0 else -2.0], dtype=np.float32)


def pendulum_over(obs, u, rng):
    # Torques outside the box, which Gymnasium clips.
    return np.array([rng.uniform(-4.0, 4.0)], dtype=np.float32)


def blackjack_threshold(limit):
    return lambda obs, u, rng: int(obs[0] < limit)


def cliff_path(actions):
    it = iter(actions)
    return lambda obs, u, rng: next(it)


def taxi_bfs_policy():
    """Visits every reward: illegal pickup/dropoff (−10), a legal dropoff at a wrong depot (−1),
    then delivery (+20)."""
    locs = [(0, 0), (0, 4), (4, 0), (4, 3)]
    plan = {"phase": "illegal"}

    def route(u, state, target):
        # Breadth-first search over the move actions in Gymnasium's own transition table.
        from collections import deque

        seen = {state: None}
        q = deque([state])
        while q:
            s = q.popleft()
            r, c, _, _ = u.decode(s)
            if (r, c) == target:
                path = []
                while seen[s] is not None:
                    s, a = seen[s]
                    path.append(a)
                return path[::-1][0] if path else None
            for a in range(4):
                ns = u.P[s][a][0][1]
                if ns not in seen:
                    seen[ns] = (s, a)
                    q.append(ns)
        return None

    def policy(obs, u, rng):
        r, c, p, d = u.decode(int(obs))
        if plan["phase"] == "illegal":
            plan["phase"] = "illegal2"
            return 5  # dropoff without the passenger: −10
        if plan["phase"] == "illegal2":
            plan["phase"] = "fetch"
            if p < 4 and (r, c) != locs[p]:
                return 4  # pickup where the passenger is not: −10
        if p < 4 and plan["phase"] == "fetch":
            a = route(u, int(obs), locs[p])
            return 4 if a is None else a
        if p == 4 and plan["phase"] == "fetch":
            plan["phase"] = "wrong"
            plan["wrong"] = next(i for i in range(4) if i != d)
        if plan["phase"] == "wrong":
            a = route(u, int(obs), locs[plan["wrong"]])
            if a is None:
                plan["phase"] = "deliver"
                return 5  # legal dropoff at a wrong depot: −1
            return a
        if p < 4:
            a = route(u, int(obs), locs[p])
            return 4 if a is None else a
        a = route(u, int(obs), locs[d])
        return 5 if a is None else a

    return policy


def main():
    check_versions()
    os.makedirs(OUT, exist_ok=True)

    eps = [record("CartPole-v1", "random", random_discrete(2), s) for s in range(8)]
    eps += [record("CartPole-v1", "balance", cartpole_balance, 100 + s) for s in range(2)]
    eps += [record("CartPole-v1", "drift", cartpole_drift, 200 + s) for s in range(2)]
    write("CartPole-v1", eps, 500)

    eps = [record("MountainCar-v0", "random", random_discrete(3), s) for s in range(8)]
    eps += [record("MountainCar-v0", "pump", mountain_pump, 100 + s) for s in range(3)]
    eps += [record("MountainCar-v0", "left", mountain_left, 200)]
    write("MountainCar-v0", eps, 200)

    eps = [record("Pendulum-v1", "random", random_torque, s) for s in range(8)]
    eps += [record("Pendulum-v1", "pump", pendulum_pump, 100 + s) for s in range(2)]
    eps += [record("Pendulum-v1", "over", pendulum_over, 200)]
    write("Pendulum-v1", eps, 200)

    eps = [record("Blackjack-v1", "random", random_discrete(2), s) for s in range(150)]
    eps += [record("Blackjack-v1", "hit_below_17", blackjack_threshold(17), 1000 + s) for s in range(150)]
    eps += [record("Blackjack-v1", "stick", blackjack_threshold(0), 2000 + s) for s in range(150)]
    write("Blackjack-v1", eps, None)

    eps = [record("CliffWalking-v1", "random", random_discrete(4), s, max_steps=400) for s in range(8)]
    eps += [record("CliffWalking-v1", "optimal", cliff_path([0] + [1] * 11 + [2]), 100)]
    eps += [record("CliffWalking-v1", "safe", cliff_path([0, 0, 0] + [1] * 11 + [2, 2, 2]), 101)]
    eps += [record("CliffWalking-v1", "fall", cliff_path([1, 0, 1, 2, 3, 2, 1, 1]), 102, max_steps=8)]
    write("CliffWalking-v1", eps, None)

    eps = [record("Taxi-v3", "random", random_discrete(6), s) for s in range(8)]
    eps += [record("Taxi-v3", "plan", taxi_bfs_policy(), 100 + s) for s in range(4)]
    write("Taxi-v3", eps, 200)


if __name__ == "__main__":
    main()
