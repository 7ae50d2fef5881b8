"""Peer runs for 13.8.2 PPO: stable-baselines3 itself on Pendulum-v1, the chapter's two configs,
on this machine, single-threaded, to compare rlbook's PPO against (rewards and speed).

Pinned: stable-baselines3==2.9.2, torch==2.15.0 (CPU use only), gymnasium==1.2.3.

    tools/.venv/bin/pip install stable-baselines3==2.9.2 torch==2.15.0 gymnasium==1.2.3
    OMP_NUM_THREADS=1 nice tools/.venv/bin/python tools/peers/ppo_sb3.py [seeds] [configs]

`seeds` is a count (seeds 0..n-1, default 3) or a comma list; `configs` is `A,B` (default).
Runs go A0, B0, A1, B1, ... so that an interrupted batch still has both configs. Each finished
run appends its rows to tools/peers/results/ (written at once, so partial batches survive):

- ppo_sb3_progress.csv: config,seed,timesteps,ep_rew_mean,fps  (one row per rollout, read
  at the end of each rollout from the same ep_info_buffer SB3's logger averages; fps as SB3
  logs it: steps since learn() started / seconds since learn() started)
- ppo_sb3_eval.csv: config,seed,mean_reward,std_reward,fps,train_seconds,eval_protocol,cpu_seconds,timesteps
  (cpu_seconds: this process's CPU time inside learn(); empty for the first runs, made before
  it was recorded)

fps is wall-clock; on a shared machine compare CPU time instead (cpu_seconds), as the book's
performance page does.

Evaluation is the chapter's, on the training VecEnv, deterministic actions:
- A: 10 rounds of `vec_env.reset()` then step all 4 envs until all are done; a round's value is
  the mean over the 4 envs of their float32-accumulated returns; mean_reward is the mean of the
  10 rounds (the chapter's "Mean Eval Reward"), std_reward the population std of the 10 rounds.
- B: `evaluate_policy(model, vec_env, n_eval_episodes=10)` (mean and population std of the
  10 Monitor episode returns).
"""

import csv
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402
from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402
from stable_baselines3.common.evaluation import evaluate_policy  # noqa: E402
from stable_baselines3.common.utils import safe_mean  # noqa: E402

torch.set_num_threads(1)

CONFIGS = {
    "A": dict(n_steps=2048, batch_size=64, n_epochs=10, learning_rate=3e-4, total=300_000),
    "B": dict(n_steps=2048, batch_size=128, n_epochs=20, learning_rate=1e-3, total=500_000),
}
OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results")


class Progress(BaseCallback):
    """One row per rollout: timesteps and ep_rew_mean as SB3's logger prints them."""

    def __init__(self):
        super().__init__()
        self.rows = []
        self.t0 = None

    def _on_training_start(self):
        self.t0 = time.time_ns()

    def _on_step(self):
        return True

    def _on_rollout_end(self):
        buf = self.model.ep_info_buffer
        rew = safe_mean([ep["r"] for ep in buf]) if len(buf) > 0 else float("nan")
        elapsed = max((time.time_ns() - self.t0) / 1e9, sys.float_info.epsilon)
        fps = int(self.model.num_timesteps / elapsed)
        self.rows.append((self.model.num_timesteps, float(rew), fps))


def eval_a(model, vec_env):
    num_envs = vec_env.num_envs
    rounds = []
    for _ in range(10):
        obs = vec_env.reset()
        done = [False] * num_envs
        total = [0] * num_envs
        while not all(done):
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, done, _ = vec_env.step(action)
            for i in range(num_envs):
                total[i] += reward[i]
        rounds.append(np.mean(total))
    return float(np.mean(rounds)), float(np.std(rounds))


def append(name, header, rows):
    path = os.path.join(OUT, name)
    new = not os.path.exists(path)
    with open(path, "a", newline="") as f:
        w = csv.writer(f)
        if new:
            w.writerow(header)
        w.writerows(rows)


def run(config, seed, save=True):
    """Trains and evaluates one run; `save` appends its rows to the CSVs."""
    c = CONFIGS[config]
    vec_env = make_vec_env("Pendulum-v1", n_envs=4, seed=seed)
    model = PPO(
        "MlpPolicy",
        vec_env,
        n_steps=c["n_steps"],
        batch_size=c["batch_size"],
        n_epochs=c["n_epochs"],
        learning_rate=c["learning_rate"],
        clip_range=0.2,
        seed=seed,
        device="cpu",
        verbose=0,
    )
    cb = Progress()
    t0, c0 = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=c["total"], callback=cb)
    train_s = time.perf_counter() - t0
    # CPU seconds of this process: on a shared machine wall time also counts other jobs.
    cpu_s = time.process_time() - c0
    fps = model.num_timesteps / train_s
    if config == "A":
        mean, std = eval_a(model, vec_env)
        protocol = "10 rounds x 4 envs"
    else:
        mean, std = evaluate_policy(model, vec_env, n_eval_episodes=10)
        protocol = "evaluate_policy 10 episodes"
    if not save:
        print(f"{config} seed {seed}: eval {mean:.2f} +/- {std:.2f}", flush=True)
        return
    append(
        "ppo_sb3_progress.csv",
        ["config", "seed", "timesteps", "ep_rew_mean", "fps"],
        [(config, seed, t, r, f) for (t, r, f) in cb.rows],
    )
    append(
        "ppo_sb3_eval.csv",
        ["config", "seed", "mean_reward", "std_reward", "fps", "train_seconds", "eval_protocol", "cpu_seconds", "timesteps"],
        [(config, seed, mean, std, round(fps, 1), round(train_s, 2), protocol, round(cpu_s, 2), model.num_timesteps)],
    )
    print(
        f"{config} seed {seed}: {model.num_timesteps} steps in {train_s:.1f} s ({fps:.0f} steps/s), "
        f"final ep_rew_mean {cb.rows[-1][1]:.2f}, eval {mean:.2f} +/- {std:.2f}",
        flush=True,
    )


def main():
    arg = sys.argv[1] if len(sys.argv) > 1 else "3"
    seeds = [int(s) for s in arg.split(",") if s] if "," in arg else list(range(int(arg)))
    configs = (sys.argv[2] if len(sys.argv) > 2 else "A,B").split(",")
    os.makedirs(OUT, exist_ok=True)
    for seed in seeds:
        for config in configs:
            run(config, seed)


if __name__ == "__main__":
    main()
