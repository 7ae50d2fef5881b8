"""Peer runs for 13.8.2 REINFORCE's solving reference: stable-baselines3's own A2C on
Pendulum-v1 with rl-baselines3-zoo's published settings, evaluated the way 13.8.2-reinforce
evaluates its trained policies, on this machine, single-threaded.

Pinned: stable-baselines3==2.9.2, torch (CPU use only), gymnasium==1.2.3.

    OMP_NUM_THREADS=1 nice -n 19 tools/.venv/bin/python tools/peers/a2c_pendulum_sb3.py [seeds] [timesteps]

`seeds` is a count (seeds 0..n-1, default 10) or a comma list; `timesteps` defaults to the zoo's
1,000,000 (a smaller number is a smoke test: its rows go to a separate CSV,
a2c_pendulum_sb3_eval_smoke.csv, never to the results). A seed already in the CSV is skipped, so
an interrupted batch resumes. Each finished run appends one row to
tools/peers/results/a2c_pendulum_sb3_eval.csv at once:

    setting,seed,mean_greedy_return,eval_episodes,timesteps,train_cpu_seconds

Setting `zoo`: rl-baselines3-zoo's `hyperparams/a2c.yml` Pendulum-v1 entry, read at zoo commit
22e3ff2450fd92033f7f032915e1f64894a09584: `normalize: True`, `n_envs: 8`, `n_timesteps: 1e6`,
`policy: MlpPolicy`, `ent_coef: 0.0`, `max_grad_norm: 0.5`, `n_steps: 8`, `gae_lambda: 0.9`,
`vf_coef: 0.4`, `gamma: 0.9`, `use_rms_prop: True`, `normalize_advantage: False`,
`learning_rate: lin_7e-4` (rl_zoo3.utils.SimpleLinearSchedule: progress_remaining × 7e-4),
`use_sde: True`, `policy_kwargs: dict(log_std_init=-2, ortho_init=False)`. As the zoo builds it
(rl_zoo3/exp_manager.py): make_vec_env with 8 DummyVecEnv copies and the seed, wrapped in
VecNormalize with the entry's gamma (the zoo copies `gamma` into the normalisation's kwargs),
and the same seed to the model. The zoo publishes -162.965 +/- 103.210 for this entry
(benchmark.md, one trained agent, 750 episodes).

Evaluation (13.8.2-reinforce's, `evaluate` in reproductions/s13_08_2_reinforce.rs): after
training, 10 deterministic episodes (model.predict(deterministic=True): the gSDE mean, clipped to
the torque bounds) of a fresh gymnasium Pendulum-v1 with its 200-step limit, the observations
normalised with the training statistics frozen (the zoo evaluates with training=False,
norm_reward=False; here `normalize_obs` of the trained wrapper, which never updates them); the
score is the mean over episodes of the sum of the raw rewards. Each episode starts from the state
rlbook's evaluation of the same seed starts from: theta = -pi + 2 pi U and theta_dot = -1 + 2 U,
the next two draws of rlbook's `eval-env` stream of that seed (`rlbook_stream.py`), set as the
environment's state after its reset. Before training, the script replays 13.8.2-reinforce's
zero-torque baseline this way and stops unless it gets the committed
results/13.8.2-reinforce/baselines.csv value for every seed.
"""

import csv
import math
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from stable_baselines3 import A2C  # noqa: E402
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402
from stable_baselines3.common.vec_env import VecNormalize  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rlbook_stream import Stream  # noqa: E402

torch.set_num_threads(1)

ZOO = dict(
    n_envs=8,
    total=1_000_000,
    ent_coef=0.0,
    max_grad_norm=0.5,
    n_steps=8,
    gae_lambda=0.9,
    vf_coef=0.4,
    gamma=0.9,
    learning_rate=7e-4,
    log_std_init=-2.0,
)
# 13.8.2-reinforce's Config::eval_episodes and its evaluation's stream name.
EVAL_EPISODES = 10
EVAL_STREAM = "eval-env"
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OUT = os.path.join(ROOT, "tools", "peers", "results")
HEADER = ["setting", "seed", "mean_greedy_return", "eval_episodes", "timesteps", "train_cpu_seconds"]


def evaluate(act, seed, episodes=EVAL_EPISODES):
    """The mean return per episode of `episodes` episodes of Pendulum-v1 acting by
    `act(raw_obs)`, each started from the next state of rlbook's evaluation stream of `seed`."""
    env = gym.make("Pendulum-v1")
    env.reset(seed=seed)
    starts = Stream(seed, EVAL_STREAM)
    total = 0.0
    for _ in range(episodes):
        env.reset()
        # rlbook's Pendulum::reset: NumPy's uniform(-h, h) = -h + (h - -h) U, theta then theta_dot.
        theta = -math.pi + (math.pi - -math.pi) * starts.uniform()
        theta_dot = -1.0 + (1.0 - -1.0) * starts.uniform()
        env.unwrapped.state = np.array([theta, theta_dot])
        obs = np.array([math.cos(theta), math.sin(theta), theta_dot], dtype=np.float32)
        while True:
            obs, reward, terminated, truncated, _ = env.step(act(obs))
            total += float(reward)
            if terminated or truncated:
                break
    env.close()
    return total / episodes


def check_starts():
    """Replays 13.8.2-reinforce's zero-torque baseline; fails unless every committed value comes out."""
    path = os.path.join(ROOT, "results", "13.8.2-reinforce", "baselines.csv")
    with open(path, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["policy"] == "zero_torque"]
    if not rows:
        sys.exit(f"{path} has no zero-torque rows to check the start states against")
    zero = np.zeros(1, dtype=np.float32)
    for r in rows:
        seed, want = int(r["seed"]), float(r["eval_return"])
        got = evaluate(lambda _obs: zero, seed)
        if abs(got - want) > 1e-6 * max(1.0, abs(want)):
            sys.exit(f"start states differ from rlbook's: zero torque seed {seed}: {got} != {want}")
    print(f"start states: {len(rows)} zero-torque baselines of 13.8.2-reinforce reproduced", flush=True)


def csv_path(total):
    name = "a2c_pendulum_sb3_eval.csv" if total == ZOO["total"] else "a2c_pendulum_sb3_eval_smoke.csv"
    return os.path.join(OUT, name)


def done_runs(total):
    path = csv_path(total)
    if not os.path.exists(path):
        return set()
    with open(path, newline="") as f:
        return {int(r["seed"]) for r in csv.DictReader(f)}


def append(total, row):
    path = csv_path(total)
    new = not os.path.exists(path)
    with open(path, "a", newline="") as f:
        w = csv.writer(f)
        if new:
            w.writerow(HEADER)
        w.writerow(row)


def run(seed, total):
    """Trains one run, evaluates it and appends its row."""
    vec_env = VecNormalize(make_vec_env("Pendulum-v1", n_envs=ZOO["n_envs"], seed=seed), gamma=ZOO["gamma"])
    lr0 = ZOO["learning_rate"]
    model = A2C(
        "MlpPolicy",
        vec_env,
        n_steps=ZOO["n_steps"],
        gamma=ZOO["gamma"],
        gae_lambda=ZOO["gae_lambda"],
        ent_coef=ZOO["ent_coef"],
        vf_coef=ZOO["vf_coef"],
        max_grad_norm=ZOO["max_grad_norm"],
        use_rms_prop=True,
        normalize_advantage=False,
        learning_rate=lambda progress_remaining: progress_remaining * lr0,
        use_sde=True,
        policy_kwargs=dict(log_std_init=ZOO["log_std_init"], ortho_init=False),
        seed=seed,
        device="cpu",
        verbose=0,
    )
    c0 = time.process_time()
    model.learn(total_timesteps=total)
    # CPU seconds of this process: on a shared machine wall time also counts other jobs.
    cpu_s = time.process_time() - c0
    # Frozen statistics: normalize_obs reads them and never updates them.
    vec_env.training = False

    def act(obs):
        return model.predict(vec_env.normalize_obs(obs), deterministic=True)[0]

    score = evaluate(act, seed)
    append(total, ["zoo", seed, score, EVAL_EPISODES, model.num_timesteps, round(cpu_s, 2)])
    print(f"zoo seed {seed}: {model.num_timesteps} steps, {cpu_s:.1f} CPU-s, mean eval return {score:.2f}", flush=True)


def main():
    arg = sys.argv[1] if len(sys.argv) > 1 else "10"
    seeds = [int(s) for s in arg.split(",") if s] if "," in arg else list(range(int(arg)))
    total = int(sys.argv[2]) if len(sys.argv) > 2 else ZOO["total"]
    os.makedirs(OUT, exist_ok=True)
    check_starts()
    done = done_runs(total)
    for seed in seeds:
        if seed in done:
            print(f"zoo seed {seed}: already in {os.path.basename(csv_path(total))}, skipped", flush=True)
            continue
        run(seed, total)


if __name__ == "__main__":
    main()
