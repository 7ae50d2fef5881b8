"""Peer runs for 13.7.2 DQN: stable-baselines3's own DQN on CartPole-v1, with published settings,
evaluated the way 13.7.2 evaluates its trained networks, on this machine, single-threaded.

Pinned: stable-baselines3==2.9.2, torch==2.15.0 (CPU use only), gymnasium==1.2.3.

    tools/.venv/bin/pip install stable-baselines3==2.9.2 torch==2.15.0 gymnasium==1.2.3
    OMP_NUM_THREADS=1 nice -n 19 tools/.venv/bin/python tools/peers/dqn_sb3.py [setting] [seeds]

`setting` is `zoo` (default) or `cleanrl_like`; `seeds` is a count (seeds 0..n-1, default 10) or
a comma list. A (setting, seed) already in the CSV is skipped, so an interrupted batch resumes.
Each finished run appends one row to tools/peers/results/dqn_sb3_eval.csv at once:

    setting,seed,mean_greedy_return,eval_episodes,timesteps,train_cpu_seconds

(train_cpu_seconds: this process's CPU time inside learn(); wall time on a shared machine also
counts other jobs.)

Settings:
- `zoo`: rl-baselines3-zoo's `hyperparams/dqn.yml` CartPole-v1 entry, read at zoo commit
  22e3ff2450fd92033f7f032915e1f64894a09584: 5e4 steps, lr 2.3e-3, batch 64, buffer 1e5,
  learning_starts 1000, gamma 0.99, target_update_interval 10, train_freq 256, gradient_steps
  128, exploration_fraction 0.16, exploration_final_eps 0.04, net_arch [256, 256]; everything
  else SB3's DQN defaults, one environment, as the zoo trains it (make_vec_env with the seed,
  and the same seed to the model).
- `cleanrl_like`: CleanRL `cleanrl/dqn.py`'s defaults (read at CleanRL commit
  fe8d8a03c41a7ef5b523e2e354bd01c363e786bb) in SB3's DQN: 5e5 steps, lr 2.5e-4, buffer 1e4,
  batch 128, learning_starts 1e4, train_freq 10, gradient_steps 1, target_update_interval 500
  (hard copies, tau 1), exploration from 1 to 0.05 over half the steps, net_arch [120, 84],
  gamma 0.99. What still differs from CleanRL's loop: SB3 minimises the Huber (smooth L1) TD loss
  where CleanRL minimises the squared error, and SB3 clips the gradient norm at 10
  (max_grad_norm) where CleanRL does not clip; SB3 copies the target every 500 steps from the
  start, CleanRL only after learning_starts (the same network until then, so the same copies);
  the random streams differ, so no run repeats a CleanRL run.

Evaluation (13.7.2's, `src/deep/dqn_loop.rs`): after training, 100 greedy episodes
(model.predict(deterministic=True), which skips SB3's epsilon) of a fresh gymnasium CartPole-v1
with its 500-step limit; the run's value is the mean return of the 100. Each episode starts from
the state rlbook's evaluation of the same seed starts from: the four uniform(-0.05, 0.05) draws
of rlbook's `eval-env` stream of that seed (`rlbook_stream.py`), set as the environment's state
after its reset. Before training, the script replays 13.7.2's constant-action baselines this way
and stops unless it gets the committed results/13.7.2/baselines.csv values for every seed, so
the start states are rlbook's. The one difference from rlbook's evaluation is the dynamics
code: gymnasium's CartPole stepped in Python rather than rlbook's Rust port of it.
"""

import csv
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from stable_baselines3 import DQN  # noqa: E402
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rlbook_stream import Stream  # noqa: E402

torch.set_num_threads(1)

SETTINGS = {
    "zoo": dict(
        total=50_000,
        learning_rate=2.3e-3,
        batch_size=64,
        buffer_size=100_000,
        learning_starts=1000,
        gamma=0.99,
        target_update_interval=10,
        train_freq=256,
        gradient_steps=128,
        exploration_fraction=0.16,
        exploration_final_eps=0.04,
        net_arch=[256, 256],
    ),
    "cleanrl_like": dict(
        total=500_000,
        learning_rate=2.5e-4,
        batch_size=128,
        buffer_size=10_000,
        learning_starts=10_000,
        gamma=0.99,
        target_update_interval=500,
        train_freq=10,
        gradient_steps=1,
        exploration_fraction=0.5,
        exploration_final_eps=0.05,
        net_arch=[120, 84],
    ),
}
# 13.7.2's Config::eval_episodes and its evaluation's stream name.
EVAL_EPISODES = 100
EVAL_STREAM = "eval-env"
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OUT = os.path.join(ROOT, "tools", "peers", "results")
CSV = "dqn_sb3_eval.csv"
HEADER = ["setting", "seed", "mean_greedy_return", "eval_episodes", "timesteps", "train_cpu_seconds"]


def evaluate(act, seed, episodes=EVAL_EPISODES):
    """Mean return of `episodes` episodes of CartPole-v1 acting by `act(obs)`, each started from
    the next state of rlbook's evaluation stream of `seed`."""
    env = gym.make("CartPole-v1")
    env.reset(seed=seed)
    starts = Stream(seed, EVAL_STREAM)
    total = 0.0
    for _ in range(episodes):
        env.reset()
        # rlbook's CartPole::reset: low + (high - low) * U[0, 1), as NumPy's uniform draws it.
        state = np.array([-0.05 + 0.1 * starts.uniform() for _ in range(4)], dtype=np.float64)
        env.unwrapped.state = state
        obs = state.astype(np.float32)
        while True:
            obs, reward, terminated, truncated, _ = env.step(act(obs))
            total += float(reward)
            if terminated or truncated:
                break
    env.close()
    return total / episodes


def check_starts():
    """Replays 13.7.2's constant-action baselines; fails unless every committed value comes out."""
    path = os.path.join(ROOT, "results", "13.7.2", "baselines.csv")
    with open(path, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["policy"].startswith("action_")]
    if not rows:
        sys.exit(f"{path} has no constant-action rows to check the start states against")
    for r in rows:
        a, seed = int(r["policy"].removeprefix("action_")), int(r["seed"])
        got = evaluate(lambda _obs: a, seed)
        if abs(got - float(r["greedy_eval_return"])) > 1e-9:
            sys.exit(f"start states differ from rlbook's: {r['policy']} seed {seed}: {got} != {r['greedy_eval_return']}")
    print(f"start states: {len(rows)} constant-action baselines of 13.7.2 reproduced", flush=True)


def done_runs():
    path = os.path.join(OUT, CSV)
    if not os.path.exists(path):
        return set()
    with open(path, newline="") as f:
        return {(r["setting"], int(r["seed"])) for r in csv.DictReader(f)}


def append(row):
    path = os.path.join(OUT, CSV)
    new = not os.path.exists(path)
    with open(path, "a", newline="") as f:
        w = csv.writer(f)
        if new:
            w.writerow(HEADER)
        w.writerow(row)


def run(setting, seed):
    """Trains one run, evaluates it and appends its row."""
    c = SETTINGS[setting]
    vec_env = make_vec_env("CartPole-v1", n_envs=1, seed=seed)
    model = DQN(
        "MlpPolicy",
        vec_env,
        learning_rate=c["learning_rate"],
        batch_size=c["batch_size"],
        buffer_size=c["buffer_size"],
        learning_starts=c["learning_starts"],
        gamma=c["gamma"],
        target_update_interval=c["target_update_interval"],
        train_freq=c["train_freq"],
        gradient_steps=c["gradient_steps"],
        exploration_fraction=c["exploration_fraction"],
        exploration_final_eps=c["exploration_final_eps"],
        policy_kwargs=dict(net_arch=c["net_arch"]),
        seed=seed,
        device="cpu",
        verbose=0,
    )
    c0 = time.process_time()
    model.learn(total_timesteps=c["total"])
    # CPU seconds of this process: on a shared machine wall time also counts other jobs.
    cpu_s = time.process_time() - c0

    def act(obs):
        return int(model.predict(obs, deterministic=True)[0])

    mean = evaluate(act, seed)
    append([setting, seed, mean, EVAL_EPISODES, model.num_timesteps, round(cpu_s, 2)])
    print(f"{setting} seed {seed}: {model.num_timesteps} steps, {cpu_s:.1f} CPU-s, greedy {mean:.2f}", flush=True)


def main():
    setting = sys.argv[1] if len(sys.argv) > 1 else "zoo"
    if setting not in SETTINGS:
        sys.exit(f"unknown setting {setting!r}: one of {', '.join(SETTINGS)}")
    arg = sys.argv[2] if len(sys.argv) > 2 else "10"
    seeds = [int(s) for s in arg.split(",") if s] if "," in arg else list(range(int(arg)))
    os.makedirs(OUT, exist_ok=True)
    check_starts()
    done = done_runs()
    for seed in seeds:
        if (setting, seed) in done:
            print(f"{setting} seed {seed}: already in {CSV}, skipped", flush=True)
            continue
        run(setting, seed)


if __name__ == "__main__":
    main()
