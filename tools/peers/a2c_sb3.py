"""Peer runs for 13.8.3 A2C: stable-baselines3's own A2C on MountainCar-v0 with
rl-baselines3-zoo's published settings, evaluated the way 13.8.3 evaluates its trained
policies, on this machine, single-threaded.

Pinned: stable-baselines3==2.9.2, torch==2.15.0 (CPU use only), gymnasium==1.2.3.

    OMP_NUM_THREADS=1 nice -n 19 tools/.venv/bin/python tools/peers/a2c_sb3.py [seeds] [timesteps]

`seeds` is a count (seeds 0..n-1, default 10) or a comma list; `timesteps` defaults to the zoo's
1,000,000 (a smaller number is a smoke test: its rows go to a separate CSV,
a2c_sb3_eval_smoke.csv, never to the results). A seed already in the CSV is skipped, so an
interrupted batch resumes. Each finished run appends one row to
tools/peers/results/a2c_sb3_eval.csv at once:

    setting,seed,greedy_success,mean_greedy_return,eval_episodes,timesteps,train_cpu_seconds

Setting `zoo`: rl-baselines3-zoo's `hyperparams/a2c.yml` MountainCar-v0 entry, read at zoo
commit 22e3ff2450fd92033f7f032915e1f64894a09584: `normalize: true`, `n_envs: 16`,
`n_timesteps: 1e6`, `policy: MlpPolicy`, `ent_coef: 0.0`; everything else SB3's A2C defaults
(n_steps 5, lr 7e-4, gamma 0.99, gae_lambda 1.0, vf_coef 0.5, max_grad_norm 0.5, RMSprop with
alpha 0.99 and eps 1e-5). As the zoo builds it (rl_zoo3/exp_manager.py): make_vec_env with 16
DummyVecEnv copies and the seed, wrapped in VecNormalize() with its defaults (the entry sets no
gamma, so VecNormalize keeps its own 0.99), and the same seed to the model.

Evaluation (13.8.3's, `src/deep/a2c.rs` `A2c::evaluate`, and `A2cVec::evaluate` in
`src/deep/a2c_vec.rs`): after training, 100 greedy episodes (model.predict(deterministic=True),
the argmax of the logits) of a fresh gymnasium MountainCar-v0 with its 200-step limit, the
observations normalised with the training statistics frozen (the zoo evaluates with
VecNormalize loaded with training=False, norm_reward=False; here `normalize_obs` of the trained
wrapper, which never updates them). Each episode starts from the state rlbook's evaluation of
the same seed starts from: position -0.6 + 0.2·U with U the next draw of rlbook's `eval-env`
stream of that seed (`rlbook_stream.py`), velocity 0, set as the environment's state after its
reset. Before training, the script replays 13.8.3's constant-action baselines this way and stops
unless it gets the committed results/13.8.3/baselines.csv values for every seed. On MountainCar
that check is weak (no constant action reaches the flag from any start, so every baseline scores
200 steps): what vouches for the start states is the stream itself, which `dqn_sb3.py` checks
against 13.7.2's committed baselines (CartPole's constant actions do depend on the start), and
the one-line affine map above, which is rlbook's `MountainCar::reset`.
"""

import csv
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

ZOO = dict(n_envs=16, total=1_000_000, ent_coef=0.0)
# 13.8.3's Config::eval_episodes and its evaluation's stream name.
EVAL_EPISODES = 100
EVAL_STREAM = "eval-env"
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OUT = os.path.join(ROOT, "tools", "peers", "results")
HEADER = [
    "setting",
    "seed",
    "greedy_success",
    "mean_greedy_return",
    "eval_episodes",
    "timesteps",
    "train_cpu_seconds",
]


def evaluate(act, seed, episodes=EVAL_EPISODES):
    """(share reaching the flag, mean steps) of `episodes` episodes of MountainCar-v0 acting by
    `act(raw_obs)`, each started from the next state of rlbook's evaluation stream of `seed`."""
    env = gym.make("MountainCar-v0")
    env.reset(seed=seed)
    starts = Stream(seed, EVAL_STREAM)
    reached, steps = 0, 0
    for _ in range(episodes):
        env.reset()
        # rlbook's MountainCar::reset: -0.6 + (-0.4 - -0.6) * U[0, 1), velocity 0.
        state = np.array([-0.6 + (-0.4 - -0.6) * starts.uniform(), 0.0], dtype=np.float64)
        env.unwrapped.state = state
        obs = state.astype(np.float32)
        while True:
            obs, _reward, terminated, truncated, _ = env.step(act(obs))
            steps += 1
            if terminated or truncated:
                reached += int(terminated)
                break
    env.close()
    return reached / episodes, steps / episodes


def check_starts():
    """Replays 13.8.3's constant-action baselines; fails unless every committed value comes out."""
    path = os.path.join(ROOT, "results", "13.8.3", "baselines.csv")
    with open(path, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["policy"].startswith("action_")]
    if not rows:
        sys.exit(f"{path} has no constant-action rows to check the start states against")
    for r in rows:
        a, seed = int(r["policy"].removeprefix("action_")), int(r["seed"])
        share, mean_steps = evaluate(lambda _obs: a, seed)
        if abs(share - float(r["greedy_success"])) > 1e-9 or abs(mean_steps - float(r["greedy_mean_steps"])) > 1e-9:
            sys.exit(f"start states differ from rlbook's: {r['policy']} seed {seed}: {share}, {mean_steps} != {r['greedy_success']}, {r['greedy_mean_steps']}")
    print(f"start states: {len(rows)} constant-action baselines of 13.8.3 reproduced", flush=True)


def csv_path(total):
    return os.path.join(OUT, "a2c_sb3_eval.csv" if total == ZOO["total"] else "a2c_sb3_eval_smoke.csv")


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
    vec_env = VecNormalize(make_vec_env("MountainCar-v0", n_envs=ZOO["n_envs"], seed=seed))
    model = A2C("MlpPolicy", vec_env, ent_coef=ZOO["ent_coef"], seed=seed, device="cpu", verbose=0)
    c0 = time.process_time()
    model.learn(total_timesteps=total)
    # CPU seconds of this process: on a shared machine wall time also counts other jobs.
    cpu_s = time.process_time() - c0
    # Frozen statistics: normalize_obs reads them and never updates them.
    vec_env.training = False

    def act(obs):
        return int(model.predict(vec_env.normalize_obs(obs), deterministic=True)[0])

    share, mean_steps = evaluate(act, seed)
    append(total, ["zoo", seed, share, -mean_steps, EVAL_EPISODES, model.num_timesteps, round(cpu_s, 2)])
    print(f"zoo seed {seed}: {model.num_timesteps} steps, {cpu_s:.1f} CPU-s, greedy success {share:.2f}, mean greedy return {-mean_steps:.2f}", flush=True)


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
