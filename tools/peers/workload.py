"""One named workload of a peer comparison, as a whole process: the Python side of
`cargo run --release --example peer_workload -- NAME` (examples/peer_workload.rs), the same
work with the chapter's Python loop or stable-baselines3. Nothing is recorded: the result of a
run is its process's CPU time, taken by examples/side_by_side.rs.

    OMP_NUM_THREADS=1 tools/.venv/bin/python tools/peers/workload.py 13.6.4
"""

import os
import runpy
import sys

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ["PEERS_NO_RECORD"] = "1"
HERE = os.path.dirname(os.path.abspath(__file__))

# name -> (peer script, its arguments): the same work as examples/peer_workload.rs's WORKLOADS.
WORKLOADS = {
    "13.6.1": ("13.6.1.py", ["10000"]),
    "13.6.2": ("13.6.2.py", ["100"]),
    "13.6.3": ("13.6.3.py", ["5000"]),
    "13.6.4": ("13.6.4.py", ["1000"]),
    "13.8.2-reinforce": ("reinforce_torch.py", ["5", "42"]),
    "13.8.3": ("a2c_torch.py", ["20", "0"]),
}
# name -> (runs, one run given its seed): the 13.9 loops of s13_09_exploration.py, each called
# for the same number of runs as examples/peer_workload.rs makes.
EXPLORATION = {
    "13.9.1-epsilon_greedy": (200, lambda x, rng: x.bandit_run("epsilon_greedy", rng)),
    "13.9.1-softmax": (50, lambda x, rng: x.bandit_run("softmax", rng)),
    "13.9.3-baseline": (20, lambda x, rng: x.shaping_run(False, rng)),
    "13.9.3-shaped": (10, lambda x, rng: x.shaping_run(True, rng)),
}
PPO = {"ppo-A": "A", "ppo-B": "B"}
# name -> (peer script, its arguments): the chapter's DQN loop for a fixed number of environment
# steps (episodes end at different steps in the two languages, so the comparison is per step):
# episodes enough never to end first, seed 0, and PER_STEP's steps (src/pages/perf/side_by_side.rs).
DQN = {"13.7.2": ("dqn_torch.py", ["1000000", "0", "3_000"])}
# name -> (Gymnasium id, steps): each environment's steps under random actions drawn up front
# from a seeded stream, reset at every episode's end (terminated or truncated), with gym.make's
# wrappers; the steps are PER_STEP's, counted so that this process runs for a few seconds.
ENV_STEPS = {
    "env-CartPole-v1": ("CartPole-v1", 100_000),
    "env-MountainCar-v0": ("MountainCar-v0", 100_000),
    "env-Pendulum-v1": ("Pendulum-v1", 60_000),
    "env-Taxi-v3": ("Taxi-v3", 100_000),
    "env-CliffWalking-v1": ("CliffWalking-v1", 150_000),
    "env-Blackjack-v1": ("Blackjack-v1", 20_000),
}


def env_steps(env_id, steps):
    """`steps` steps of gym.make(env_id), actions drawn before the loop (as tools/peer_envs.py
    draws them), reset at every episode's end."""
    import gymnasium as gym
    import numpy as np

    env = gym.make(env_id)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    space = env.action_space
    if isinstance(space, gym.spaces.Discrete):
        actions = [int(a) for a in rng.integers(space.n, size=steps)]
    else:
        actions = [np.array([a], dtype=np.float32) for a in rng.uniform(-2.0, 2.0, size=steps)]
    total = 0.0
    for a in actions:
        _, reward, terminated, truncated, _ = env.step(a)
        total += reward
        if terminated or truncated:
            env.reset()
    return total


def main():
    name = sys.argv[1] if len(sys.argv) > 1 else ""
    sys.path.insert(0, HERE)
    if name in PPO:
        import ppo_sb3

        ppo_sb3.run(PPO[name], 0, save=False)
    elif name in EXPLORATION:
        import numpy as np
        import s13_09_exploration

        runs, one = EXPLORATION[name]
        for seed in range(runs):
            one(s13_09_exploration, np.random.default_rng(seed))
    elif name in ENV_STEPS:
        env_steps(*ENV_STEPS[name])
    elif name in WORKLOADS or name in DQN:
        script, args = WORKLOADS.get(name) or DQN[name]
        sys.argv = [script] + args
        runpy.run_path(os.path.join(HERE, script), run_name="__main__")
    else:
        valid = [*WORKLOADS, *EXPLORATION, *PPO, *DQN, *ENV_STEPS]
        sys.exit(f"unknown workload {name!r}; valid: {', '.join(valid)}")


if __name__ == "__main__":
    main()
